#!/usr/bin/env python3
"""Does Blender play what chainshift writes, with the same pose? (issue 14 item 3.)

    python3 scripts/blender_pose_check.py [OUT.glb:CLIP | OUT.gltf:CLIP | OUT.bvh]... [--report BAKE.json]...
                                          [--blender blender]

Imports every output named, and every output of every job of a `chainshift bake --json` report, in one
headless Blender session (`blender -b`: its glTF importer, and its BVH importer for .bvh), and checks
against this script's own reading of each file (plain numpy: glTF node TRS with LINEAR keys and slerp,
BVH offsets and Euler channels): every joint's world position at five key times to 1e-4 of the rest
height; the bone count; the action (named after the clip for glTF) and its frame range; for BVH the
scene's frame rate; for glTF that the meshes and materials are there (as many as written, and as many
as the bake's target has). One line per output; exit 1 when anything differs, 2 when Blender is missing.
"""
import argparse
import json
import os
import shutil
import struct
import subprocess
import sys
import tempfile

import numpy as np

BLENDER_SIDE = r"""
import json, sys
import numpy
if not hasattr(numpy, "bool"):
    numpy.bool = bool
import bpy
import time
# Blender 3.4's BVH importer opens files with mode "rU", which Python 3.11 refuses.
import builtins
import io_anim_bvh.import_bvh as import_bvh
import_bvh.open = lambda file, mode="r", *a, **k: builtins.open(file, mode.replace("U", ""), *a, **k)
jobs_json, out_json = sys.argv[sys.argv.index("--") + 1:]
results = []
for job in json.load(open(jobs_json)):
    path, clip, times = job["path"], job["clip"], job["times"]
    start = time.time()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    out = {"path": path, "clip": clip, "poses": []}
    if path.lower().endswith(".bvh"):
        bpy.ops.import_anim.bvh(filepath=path, axis_forward="-Z", axis_up="Y", rotate_mode="NATIVE", update_scene_fps=True,
                                update_scene_duration=True, use_fps_scale=False)
        out["fps"] = scene.render.fps / scene.render.fps_base
    else:
        scene.render.fps, scene.render.fps_base = 1000, 1.0  # 1 ms frames: key times land on (sub)frames
        bpy.ops.import_scene.gltf(filepath=path)
    arm = next(o for o in bpy.data.objects if o.type == "ARMATURE")
    out["bones"] = len(arm.data.bones)
    out["bone_names"] = [b.name for b in arm.data.bones]
    out["actions"] = [a.name for a in bpy.data.actions]
    out["meshes"] = len([o for o in bpy.data.objects if o.type == "MESH"])
    out["materials"] = sorted(m.name for m in bpy.data.materials)
    # glTF: Blender names the armature's action "<clip>_<armature object>" ("<clip>_<mesh>" holds morph
    # weights); BVH: the action is the armature's own.
    if path.lower().endswith(".bvh"):
        action = arm.animation_data.action if arm.animation_data else None
    else:
        actions = [a for a in bpy.data.actions if a.name == clip + "_" + arm.name] or [a for a in bpy.data.actions if a.name == clip]
        action = actions[0] if actions else None
        if action:
            arm.animation_data.action = action
    if action:
        out["action"] = action.name
        out["frame_range"] = list(action.frame_range)
        for f in times:
            scene.frame_set(int(f // 1), subframe=f % 1)
            heads = {}
            for pb in arm.pose.bones:
                p = arm.matrix_world @ pb.head
                heads[pb.name] = [p.x, p.z, -p.y]  # Blender Z-up to Y-up
            out["poses"].append(heads)
    out["seconds"] = time.time() - start
    results.append(out)
json.dump(results, open(out_json, "w"))
"""


def read_gltf(path):
    data = open(path, "rb").read()
    if data[:4] == b"glTF":
        n = struct.unpack_from("<I", data, 12)[0]
        doc = json.loads(data[20:20 + n])
        blob = data[20 + n + 8:]
        buffers = [blob]
    else:
        doc = json.loads(data)
        buffers = [open(os.path.join(os.path.dirname(path), b["uri"]), "rb").read() for b in doc["buffers"]]
    return doc, buffers


_accessors = {}


def accessor(doc, buffers, i):
    """Float accessor i as an (count, n) array (chainshift writes tightly packed floats)."""
    key = (id(doc), i)
    if key not in _accessors:
        a = doc["accessors"][i]
        v = doc["bufferViews"][a["bufferView"]]
        n = {"SCALAR": 1, "VEC3": 3, "VEC4": 4, "MAT4": 16}[a["type"]]
        start = v.get("byteOffset", 0) + a.get("byteOffset", 0)
        stride = v.get("byteStride", 4 * n)
        raw = np.frombuffer(buffers[v["buffer"]], dtype=np.uint8, count=stride * (a["count"] - 1) + 4 * n, offset=start)
        rows = np.lib.stride_tricks.as_strided(raw, shape=(a["count"], 4 * n), strides=(stride, 1))
        _accessors[key] = np.ascontiguousarray(rows).view("<f4").reshape(a["count"], n).astype(float)
    return _accessors[key]


def quat_matrix(q):
    x, y, z, w = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def slerp(a, b, u):
    d = np.dot(a, b)
    if d < 0:
        b, d = -b, -d
    if d > 0.9995:
        r = a + u * (b - a)
        return r / np.linalg.norm(r)
    th = np.arccos(d)
    return (np.sin((1 - u) * th) * a + np.sin(u * th) * b) / np.sin(th)


def sample(times, values, t, rotation):
    if t <= times[0]:
        return values[0]
    if t >= times[-1]:
        return values[-1]
    k = np.searchsorted(times, t) - 1
    u = (t - times[k]) / (times[k + 1] - times[k])
    return slerp(values[k], values[k + 1], u) if rotation else values[k] + u * (values[k + 1] - values[k])


def world_positions(doc, buffers, anim, t):
    nodes = doc["nodes"]
    trs = []
    for n in nodes:
        trs.append({"translation": np.array(n.get("translation", [0, 0, 0]), float),
                    "rotation": np.array(n.get("rotation", [0, 0, 0, 1]), float),
                    "scale": np.array(n.get("scale", [1, 1, 1]), float)})
    for c in anim["channels"]:
        path = c["target"]["path"]
        if path == "weights":
            continue
        s = anim["samplers"][c["sampler"]]
        trs[c["target"]["node"]][path] = sample(accessor(doc, buffers, s["input"])[:, 0], accessor(doc, buffers, s["output"]), t,
                                                path == "rotation")
    parent = {}
    for i, n in enumerate(nodes):
        for ch in n.get("children", []):
            parent[ch] = i
    world = {}

    def get(i):
        if i in world:
            return world[i]
        m = np.eye(4)
        if "matrix" in nodes[i]:
            m = np.array(nodes[i]["matrix"]).reshape(4, 4).T
        else:
            m[:3, :3] = quat_matrix(trs[i]["rotation"]) * trs[i]["scale"]
            m[:3, 3] = trs[i]["translation"]
        world[i] = get(parent[i]) @ m if i in parent else m
        return world[i]

    return [get(i)[:3, 3] for i in range(len(nodes))]  # by node index: a mesh may share a joint's name


def euler_matrix(order, angles_deg):
    """BVH rotation channels in file order: R = R_first * R_second * R_third."""
    m = np.eye(3)
    for axis, deg in zip(order, angles_deg):
        c, s_ = np.cos(np.radians(deg)), np.sin(np.radians(deg))
        r = {"X": [[1, 0, 0], [0, c, -s_], [0, s_, c]], "Y": [[c, 0, s_], [0, 1, 0], [-s_, 0, c]],
             "Z": [[c, -s_, 0], [s_, c, 0], [0, 0, 1]]}[axis]
        m = m @ np.array(r)
    return m


def read_bvh(path):
    """Joints (name, parent, offset, channels) and the motion rows of a BVH file."""
    tokens = open(path).read().split()
    joints, stack, i = [], [], 0
    while tokens[i] != "MOTION":
        t = tokens[i]
        if t in ("ROOT", "JOINT"):
            joints.append({"name": tokens[i + 1], "parent": stack[-1] if stack else -1, "offset": None, "channels": []})
            i += 2
        elif t == "End":
            joints.append({"name": None, "parent": stack[-1], "offset": None, "channels": []})  # an end site
            i += 2
        elif t == "{":
            stack.append(len(joints) - 1)
            i += 1
        elif t == "}":
            stack.pop()
            i += 1
        elif t == "OFFSET":
            joints[stack[-1]]["offset"] = np.array([float(x) for x in tokens[i + 1:i + 4]])
            i += 4
        elif t == "CHANNELS":
            n = int(tokens[i + 1])
            joints[stack[-1]]["channels"] = tokens[i + 2:i + 2 + n]
            i += 2 + n
        else:
            i += 1
    frames = int(tokens[tokens.index("Frames:") + 1])
    frame_time = float(tokens[tokens.index("Time:") + 1])
    values = np.array([float(x) for x in tokens[tokens.index("Time:") + 2:]]).reshape(frames, -1)
    return joints, values, frame_time


def bvh_positions(joints, row):
    """World position of every joint (not end sites) for one motion row; position channels replace
    the offset, as Blender's importer and our writer read them."""
    world, out, k = {}, {}, 0
    for ji, j in enumerate(joints):
        if j["name"] is None:
            continue
        t = j["offset"].copy()
        rot_axes, rot_values = [], []
        for ch in j["channels"]:
            v = row[k]
            k += 1
            if ch.endswith("position"):
                t["XYZ".index(ch[0])] = v
            else:
                rot_axes.append(ch[0])
                rot_values.append(v)
        m = np.eye(4)
        m[:3, :3] = euler_matrix(rot_axes, rot_values)
        m[:3, 3] = t
        world[ji] = world[j["parent"]] @ m if j["parent"] >= 0 else m
        out[j["name"]] = world[ji][:3, 3]
    return out


def mesh_nodes(doc):
    return len([n for n in doc["nodes"] if "mesh" in n])


def gltf_job(path, clip, target):
    """What Blender must show for a glTF output: pose at five key times, bones, meshes, materials."""
    doc, buffers = read_gltf(path)
    anim = next((a for a in doc.get("animations", []) if a.get("name") == clip), None)
    if anim is None:
        raise SystemExit("%s: no animation named %s" % (path, clip))
    key_times = np.unique(np.concatenate([accessor(doc, buffers, s["input"])[:, 0] for s in anim["samplers"]]))
    times = [float(key_times[int(round(i * (len(key_times) - 1) / 4))]) for i in range(5)]
    joint_nodes = sorted({j for skin in doc.get("skins", []) for j in skin["joints"]})
    rest = world_positions(doc, buffers, {"channels": [], "samplers": []}, 0.0)
    ys = [rest[j][1] for j in joint_nodes]
    expected = [{doc["nodes"][j]["name"]: world_positions(doc, buffers, anim, t)[j] for j in joint_nodes} for t in times]
    want = {"bones": len(joint_nodes), "frame_range": [key_times[0] * 1000.0, key_times[-1] * 1000.0],
            "meshes": mesh_nodes(doc), "materials": len(doc.get("materials", []))}
    if target:
        tdoc, _ = read_gltf(target)
        want["target_meshes"], want["target_materials"] = mesh_nodes(tdoc), len(tdoc.get("materials", []))
    return {"path": os.path.abspath(path), "clip": clip, "times": [t * 1000.0 for t in times]}, expected, max(ys) - min(ys), want


def bvh_job(path):
    joints, values, frame_time = read_bvh(path)
    frames = len(values)
    picks = [int(round(i * (frames - 1) / 4)) for i in range(5)]
    expected = [bvh_positions(joints, values[f]) for f in picks]
    ys = [p[1] for p in bvh_positions(joints, values[0]).values()]
    rest_ys = []
    world = {}
    for ji, j in enumerate(joints):  # rest height: offsets only
        world[ji] = (world[j["parent"]] if j["parent"] >= 0 else np.zeros(3)) + j["offset"]
        rest_ys.append(world[ji][1])
    want = {"bones": len([j for j in joints if j["name"]]), "frame_range": [1.0, float(frames)], "fps": 1.0 / frame_time}
    return {"path": os.path.abspath(path), "clip": None, "times": [1.0 + f for f in picks]}, expected, max(rest_ys) - min(rest_ys), want


def compare(job, expected, height, want, got):
    label = "%s%s" % (os.path.basename(job["path"]), " [%s]" % job["clip"] if job["clip"] else "")
    problems = []
    if got["bones"] != want["bones"]:
        problems.append("%d bones in Blender, %d written" % (got["bones"], want["bones"]))
    if "action" not in got:
        problems.append("no action%s in Blender (actions: %s)" % (" named " + job["clip"] if job["clip"] else "", got["actions"]))
    else:
        fr = got["frame_range"]
        if abs(fr[0] - want["frame_range"][0]) > 0.5 or abs(fr[1] - want["frame_range"][1]) > 0.5:
            problems.append("frame range %s in Blender, %s written" % (fr, want["frame_range"]))
    if "fps" in want and abs(got.get("fps", 0.0) - want["fps"]) > 1e-3 * want["fps"]:
        problems.append("scene fps %s in Blender, %.4f written" % (got.get("fps"), want["fps"]))
    if "meshes" in want:
        if got["meshes"] != want["meshes"] or want.get("target_meshes", want["meshes"]) != want["meshes"]:
            problems.append("meshes: %d in Blender, %d written, %s in the target" % (got["meshes"], want["meshes"], want.get("target_meshes")))
        if len(got["materials"]) < want["materials"] or want.get("target_materials", want["materials"]) != want["materials"]:
            problems.append("materials: %d in Blender, %d written, %s in the target" %
                            (len(got["materials"]), want["materials"], want.get("target_materials")))
    worst_all = 0.0
    for t, heads, ours in zip(job["times"], got["poses"], expected):
        missing = [n for n in ours if n not in heads]
        if missing:
            problems.append("joints missing in Blender: %s" % missing[:5])
            break
        worst, name = max((float(np.linalg.norm(np.array(heads[n]) - ours[n])) / height, n) for n in ours)
        worst_all = max(worst_all, worst)
        if worst > 1e-4:
            problems.append("at %s %.4g: %s off by %.3g of height" % ("frame" if job["clip"] is None else "ms", t, name, worst))
    extra = ", %d meshes, %d materials" % (got["meshes"], len(got["materials"])) if "meshes" in want else ", %.3f fps" % got.get("fps", 0)
    print("%s: %d bones, action %s, frames %s%s; worst joint over 5 times %.2g of height (%.1f s)%s" %
          (label, got["bones"], got.get("action"), got.get("frame_range"), extra, worst_all, got.get("seconds", 0),
           "" if not problems else " -- " + "; ".join(problems)))
    return not problems


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("outputs", nargs="*", help="FILE.glb|.gltf:CLIP or FILE.bvh")
    ap.add_argument("--report", action="append", default=[], help="a `chainshift bake --json` report: every output of every job")
    ap.add_argument("--blender", default="blender")
    a = ap.parse_args()
    if not shutil.which(a.blender):
        print("blender_pose_check: no '%s' on PATH (Debian: apt-get install blender)" % a.blender)
        return 2
    todo = []  # (kind, path, clip, target)
    for item in a.outputs:
        path, _, clip = item.partition(":") if not item.lower().endswith(".bvh") else (item, "", "")
        todo.append((path, clip or None, None))
    for r in a.report:
        rep = json.load(open(r))
        for job in rep["jobs"]:
            if not job.get("ok"):
                print("blender_pose_check: %s: job %d failed in the bake" % (r, job["index"]))
                return 1
            for c in job["clips"]:
                todo.append((c["output"], None if c["output"].lower().endswith(".bvh") else c["name"], job["target"]))
    if not todo:
        ap.error("nothing to check")
    jobs, checks = [], []
    for path, clip, target in todo:
        if path.lower().endswith(".bvh"):
            job = bvh_job(path)
        else:
            target = target if target and not target.lower().endswith((".bvh", ".fbx")) else None
            job = gltf_job(path, clip, target)
        jobs.append(job[0])
        checks.append(job)
    with tempfile.TemporaryDirectory() as tmp:
        script, jobs_json, out = os.path.join(tmp, "side.py"), os.path.join(tmp, "jobs.json"), os.path.join(tmp, "out.json")
        open(script, "w").write(BLENDER_SIDE)
        json.dump(jobs, open(jobs_json, "w"))
        r = subprocess.run([a.blender, "-b", "--factory-startup", "-P", script, "--", jobs_json, out], stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, text=True)
        if r.returncode != 0 or not os.path.exists(out):
            print(r.stdout[-3000:])
            print("blender_pose_check: Blender failed (exit %d)" % r.returncode)
            return 1
        got = json.load(open(out))
    ok = all([compare(job, expected, height, want, g) for (job, expected, height, want), g in zip(checks, got)])
    print("blender_pose_check: %d outputs, %s" % (len(checks), "all play in Blender as written" if ok else "SOME DIFFER"))
    return 0 if ok else 1


sys.exit(main())
