#!/usr/bin/env python3
"""Prints the canonical frame of every character under tests/data as `chainshift inspect --json`
finds it (facing, mirror cost, the facing votes): the README's "Canonical frames" table.

    python3 scripts/canonical_table.py [--exe build/chainshift]

Every bundled file faces +Z with +Y up and its left at +X (hand-labelled); the table shows what
decided it. Needs nothing outside the repository.
"""
import argparse
import json
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FILES = ["cmu_01_01.bvh", "cesiumman_walk.bvh", "fox_run.bvh", "cesiumman/CesiumMan.gltf", "Fox.glb", "RobotExpressive.glb",
         "kaykit_mannequin/manny_med_mod.gltf", "KayKit_Rig_Medium_MovementBasic.glb", "rigify_human.glb",
         "rigify_basic_human_tpose_cm.glb"] + ["quaternius/" + f for f in
        ["Wolf.glb", "Horse.glb", "Stag.glb", "Trex.glb", "Apatosaurus.glb", "Spider.glb", "George.glb", "Adventurer_Man.glb"]]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--exe", default=os.path.join(ROOT, "build", "chainshift"))
    a = ap.parse_args()
    cues = ["toes", "knees", "head", "poles"]
    print("| file | forward | left | mirror cost (heights) | " + " | ".join(cues) + " | pelvis |")
    print("|---|---|---|---|" + "---|" * len(cues) + "---|")
    for f in FILES:
        r = subprocess.run([a.exe, "inspect", os.path.join(ROOT, "tests/data", f), "--json"], capture_output=True, text=True)
        if r.returncode != 0:
            print(f"| {f} | inspect failed: {r.stderr.strip()} |")
            continue
        j = json.loads(r.stdout)
        c = j["canonical"]
        axis = lambda v: "(" + ", ".join("%.2f" % x + "" for x in v) + ")"
        votes = " | ".join("%+.3f" % c["facing_votes"].get(k, 0.0) for k in cues)
        print(f"| {f} | {axis(c['forward'])} | {axis(c['left'])} | {c['symmetry_cost']:.4f} | {votes} | {j['pelvis']} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
