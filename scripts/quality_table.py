#!/usr/bin/env python3
"""Retargets every pair of the quality study with the default command (no mapping, no hint files)
and scores each output with the independent evaluator; prints the README's quality table.

    /usr/bin/python3 scripts/quality_table.py [--eval ../shared/eval] [--exe build/chainshift]
                                              [--out out/quality] [--json FILE] [--only SUBSTRING]

The evaluator (Python + numpy, no code shared with the engine) is not part of this repository: it
lives in the team's shared folder; pass its location with --eval. Every pair is run exactly as a
user runs `chainshift retarget SOURCE TARGET -o OUT --clip CLIP`.
"""

import argparse
import json
import os
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
D = "tests/data"
Q = "tests/data/quaternius"

# (label, kind, source file, source clip or None, target file). kind: humanoid or creature, which
# decides the targets (issue 11: humanoid mean <= 2, p95 <= 10 deg; creature mean <= 5, p95 <= 15).
PAIRS = [
    ("cmu_01_01 -> CesiumMan", "humanoid", f"{D}/cmu_01_01.bvh", None, f"{D}/cesiumman/CesiumMan.gltf"),
    ("cmu_01_01 -> rigify_human", "humanoid", f"{D}/cmu_01_01.bvh", None, f"{D}/rigify_human.glb"),
    ("cmu_01_01 -> rigify_basic", "humanoid", f"{D}/cmu_01_01.bvh", None, f"{D}/rigify_basic_human_tpose_cm.glb"),
    ("cmu_01_01 -> RobotExpressive", "humanoid", f"{D}/cmu_01_01.bvh", None, f"{D}/RobotExpressive.glb"),
    ("cmu_01_01 -> KayKit mannequin", "humanoid", f"{D}/cmu_01_01.bvh", None, f"{D}/kaykit_mannequin/manny_med_mod.gltf"),
    ("KayKit Walking_A -> CesiumMan", "humanoid", f"{D}/KayKit_Rig_Medium_MovementBasic.glb", "Rig_Medium|Walking_A", f"{D}/cesiumman/CesiumMan.gltf"),
    ("KayKit Walking_A -> RobotExpressive", "humanoid", f"{D}/KayKit_Rig_Medium_MovementBasic.glb", "Rig_Medium|Walking_A", f"{D}/RobotExpressive.glb"),
    ("KayKit Walking_A -> rigify_human", "humanoid", f"{D}/KayKit_Rig_Medium_MovementBasic.glb", "Rig_Medium|Walking_A", f"{D}/rigify_human.glb"),
    ("cmu_01_01 -> Adventurer_Man", "humanoid", f"{D}/cmu_01_01.bvh", None, f"{Q}/Adventurer_Man.glb"),
    ("cmu_01_01 -> George", "humanoid", f"{D}/cmu_01_01.bvh", None, f"{Q}/George.glb"),
    ("George Walk -> CesiumMan", "humanoid", f"{Q}/George.glb", "Walk", f"{D}/cesiumman/CesiumMan.gltf"),
    ("Trex Run -> rigify_human", "creature", f"{Q}/Trex.glb", "Armature|TRex_Run", f"{D}/rigify_human.glb"),
    ("Fox Run -> Wolf", "creature", f"{D}/Fox.glb", "Run", f"{Q}/Wolf.glb"),
    ("Wolf Gallop -> Horse", "creature", f"{Q}/Wolf.glb", "AnimalArmature|Gallop", f"{Q}/Horse.glb"),
    ("Horse Gallop -> Stag", "creature", f"{Q}/Horse.glb", "AnimalArmature|Gallop", f"{Q}/Stag.glb"),
    ("Stag Walk -> Fox", "creature", f"{Q}/Stag.glb", "AnimalArmature|Walk", f"{D}/Fox.glb"),
    ("Apatosaurus Walk -> Horse", "creature", f"{Q}/Apatosaurus.glb", "Armature|Apatosaurus_Walk", f"{Q}/Horse.glb"),
]

LIMITS = {"humanoid": (2.0, 10.0), "creature": (5.0, 15.0)}
DRIFT_LIMIT = 1e-5
GROUND_LIMIT = 0.03


def run(cmd):
    return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)


AGREEMENT_SCRIPT = r"""
import json, sys
import numpy as np
sys.path.insert(0, sys.argv[1])
import evaluate as E
src, tgt, _ = E.load_pair(sys.argv[2], sys.argv[3], max_frames=int(sys.argv[4]) or None)
mapn = E.name_mapper(src.ch.kind, tgt.ch.kind)
feet = [f for f in E.FEET[src.ch.kind] if src.has(f) and tgt.has(mapn(f))]
def down(track, names):
    Y = np.stack([track.lm(n)[:, 1] for n in names], axis=1)
    return (Y - Y.min()) < E.CONTACT_FRACTION * track.ch.height
s, t = down(src, feet), down(tgt, [mapn(f) for f in feet])
# Ground offset with each foot measured from its own rest height (issue 12, item 3): as the
# evaluator's ground_offset.value_anatomy (source from its clip's ground, target from its rest
# ground, medians over frames of the lowest foot), except that each foot's rest height is taken off
# that foot before the lowest is chosen, instead of the lowest rest foot's off the lowest foot.
# None when no foot stands at rest on both sides.
# Only feet that stand at rest on both sides (within a fifth of the height of the floor): a Trex's
# "front feet" are its hands, and a T-posed human's hands are no feet.
def rest_height(track, n):
    ch = track.ch
    return (float(ch.canonical(ch.rest[ch.lm[n]])[1]) - ch.ground) / ch.height
def above_own_rest(track, names, ground):
    rest = np.array([rest_height(track, n) for n in names])
    Y = np.stack([(track.lm(n)[:, 1] - ground) / track.ch.height for n in names], axis=1)
    return float(np.median((Y - rest[None, :]).min(axis=1)))
standing = [f for f in feet if rest_height(src, f) <= 0.2 and rest_height(tgt, mapn(f)) <= 0.2]
core = ~np.asarray(src.ch.asset.skeleton.end_site, bool)
src_ground = float(np.percentile(src.C[:, core, 1].min(axis=1), E.GROUND_PERCENTILE))
ground = (above_own_rest(tgt, [mapn(f) for f in standing], tgt.ch.ground) - above_own_rest(src, standing, src_ground)
          if standing else None)
json.dump({"agreement": float((s == t).mean()),
           "per_foot": {f: float((s[:, i] == t[:, i]).mean()) for i, f in enumerate(feet)},
           "ground_per_foot": ground}, sys.stdout)
"""


def contact_agreement(eval_dir, src_arg, out_arg, max_frames):
    """The fraction of (frame, foot) pairs on which the output's foot is in contact exactly when the
    source's is, both labelled as the evaluator's foot_sliding labels them (the ankle landmark within
    5 % of the character's height above the clip's lowest foot point), on the evaluator's frames.
    Also the ground offset with each foot from its own rest height (see AGREEMENT_SCRIPT). Computed
    with the evaluator's own loader and landmarks (imported, not changed)."""
    r = run(["/usr/bin/python3", "-c", AGREEMENT_SCRIPT, eval_dir, src_arg, out_arg, str(max_frames)])
    return json.loads(r.stdout) if r.returncode == 0 else None


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--eval", default=os.path.join(ROOT, "..", "shared", "eval"))
    ap.add_argument("--exe", default=os.path.join(ROOT, "build", "chainshift"))
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "quality"))
    ap.add_argument("--json", default=None, help="also write every evaluator report to this file")
    ap.add_argument("--only", default=None, help="run only the pairs whose label contains this text")
    # Every frame by default, as the evaluator runs for a user: the slide ratio is a speed over frame
    # pairs, and 400 frames spaced out over CMU's 2752 measured cmu_01_01 -> RobotExpressive at 1.75
    # where every frame gives 1.31.
    ap.add_argument("--max-frames", type=int, default=0, help="evaluate at most N evenly spaced frames (default 0: every frame)")
    ap.add_argument("--retarget-args", default="", help="study only: extra arguments for every retarget (e.g. '--weights median=0,min=1.7')")
    ap.add_argument("--update-readme", action="store_true",
                    help="replace the table between the quality-table markers in README.md with this run's")
    a = ap.parse_args()
    evaluate = os.path.join(a.eval, "evaluate.py")
    if not os.path.exists(evaluate):
        sys.exit(f"quality_table: no evaluator at {evaluate} (pass --eval DIR)")
    os.makedirs(a.out, exist_ok=True)
    rows, reports = [], {}
    passed = passed_evaluator_ground = 0
    pairs = [p for p in PAIRS if not a.only or a.only in p[0]]
    for label, kind, src, clip, tgt in pairs:
        stem = label.replace(" -> ", "_on_").replace(" ", "_")
        out = os.path.join(a.out, stem + ".glb")
        cmd = [a.exe, "retarget", src, tgt, "-o", out]
        if clip:
            cmd += ["--clip", clip]
        cmd += a.retarget_args.split()
        t0 = time.time()
        r = run(cmd)
        if r.returncode != 0:
            rows.append((label, kind, None, "retarget failed: " + (r.stderr.strip().splitlines() or ["?"])[-1]))
            continue
        # The retargeted clip is the output's last one (a target may already hold a clip of the same
        # name, e.g. a Quaternius animal's own "AnimalArmature|Gallop").
        info = run([a.exe, "inspect", out, "--json"])
        out_clip = str(len(json.loads(info.stdout)["clips"]) - 1) if info.returncode == 0 else "-1"
        src_arg = src + (":" + clip if clip else "")
        limit = ["--max-frames", str(a.max_frames)] if a.max_frames > 0 else []
        e = run(["/usr/bin/python3", evaluate, src_arg, out + ":" + out_clip, "--json"] + limit)
        if e.returncode != 0:
            rows.append((label, kind, None, "evaluate failed: " + (e.stderr.strip().splitlines() or ["?"])[-1]))
            continue
        rep = json.loads(e.stdout)
        rep["contact_agreement"] = contact_agreement(a.eval, src_arg, out + ":" + out_clip, a.max_frames)
        reports[label] = rep
        rows.append((label, kind, rep, "%.1f s" % (time.time() - t0)))
    lines = ["| pair | kind | dir mean / p95 (deg) | L/R swapped | drift (height) | ground offset (evaluator) | ground, each foot from its rest | slide ratio | contact agreement | verdict | meets targets |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for label, kind, rep, note in rows:
        if rep is None:
            lines.append(f"| {label} | {kind} | {note} | | | | | | | | no |")
            continue
        d = rep["direction_error_deg"]["overall"]
        mean, p95 = d["mean"], d["p95"]
        lr = rep["left_right_swapped"]["swapped"]
        drift = rep["bone_length_drift"]["max"]
        ground = rep["ground_offset"]["value_anatomy"]
        slide = rep["foot_sliding"].get("ratio")
        verdict = rep["verdict"]
        lm, lp = LIMITS[kind]
        agree = rep.get("contact_agreement")
        own = None if agree is None else agree.get("ground_per_foot")
        ok = (mean <= lm and p95 <= lp and lr is not True and drift <= DRIFT_LIMIT and own is not None
              and abs(own) <= GROUND_LIMIT)
        passed += ok
        passed_evaluator_ground += ok and abs(ground) <= GROUND_LIMIT
        slide_s = "-" if slide is None else "%.2f" % slide
        agree_s = "-" if agree is None else "%.0f %%" % (100.0 * agree["agreement"])
        own_s = "-" if own is None else "%+.3f" % own
        lines.append(f"| {label} | {kind} | {mean:.2f} / {p95:.1f} | {lr} | {drift:.1e} | {ground:+.3f} | {own_s} | {slide_s} | {agree_s} | {verdict} | {'yes' if ok else 'no'} |")
    lines.append("")
    lines.append(f"{passed} of {len(rows)} pairs meet every target (humanoid mean <= 2 deg, p95 <= 10; creature mean <= 5, "
                 f"p95 <= 15; L/R right; drift <= 1e-5 of height; |ground, each foot from its rest| <= 0.03 of height); "
                 f"{passed_evaluator_ground} with the evaluator's ground offset instead (value_anatomy: the lowest rest "
                 f"foot's height taken off the lowest foot, which differs where front and hind feet rest at different "
                 f"heights: the Fox's fore-leg ends at its wrist, 0.11 of height up). Contact agreement: "
                 f"the share of frame-foot pairs on which the output's ankle is down exactly when the source's is, both "
                 f"labelled as the evaluator's foot_sliding labels them (issue 12's target: >= 90 %; not part of the "
                 f"targets counted here).")
    print("\n".join(lines))
    if a.update_readme:
        readme = os.path.join(ROOT, "README.md")
        text = open(readme).read()
        begin, end = "<!-- quality-table:begin -->", "<!-- quality-table:end -->"
        if begin not in text or end not in text:
            sys.exit("quality_table: README.md has no quality-table markers")
        head, rest = text.split(begin, 1)
        _, tail = rest.split(end, 1)
        with open(readme, "w") as f:
            f.write(head + begin + "\n" + "\n".join(lines) + "\n" + end + tail)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(reports, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
