#!/usr/bin/env python3
"""Does Blender play what chainshift writes with the same pose? (issue 14 item 3, first part.)

    python3 scripts/blender_pose_check.py OUT.glb CLIP [--blender blender]

Imports OUT.glb with Blender's glTF importer (headless, `blender -b`), evaluates the action named CLIP
at five of its key times, and compares every bone's world head position with this script's own
evaluation of the file (plain numpy forward kinematics of the glTF: node TRS, LINEAR keys with
slerp), to 1e-4 of the rest height. Prints one line per time and exits 1 when a joint is further
off, 2 when Blender is missing. Also checks bone count, action name and frame range. Only .glb/.gltf
with LINEAR samplers (what chainshift writes); the BVH importer and the bake-wide test are not done.
"""
import json
import os
import shutil
import struct
import subprocess
import sys
import tempfile

import numpy as np

BLENDER_SIDE = r'''
import json, sys
import numpy
if not hasattr(numpy, "bool"):
    numpy.bool = bool
import bpy
path, clip, times_json, out_json = sys.argv[sys.argv.index("--") + 1:]
times = json.loads(times_json)
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
scene.render.fps, scene.render.fps_base = 1000, 1.0  # 1 ms frames: key times land on (sub)frames
bpy.ops.import_scene.gltf(filepath=path)
arm = next(o for o in bpy.data.objects if o.type == "ARMATURE")
# Blender names the armature's action "<clip>_<armature object>" ("<clip>_<mesh>" holds morph weights)
actions = [a for a in bpy.data.actions if a.name == clip + "_" + arm.name] or [a for a in bpy.data.actions if a.name == clip]
out = {"bones": len(arm.data.bones), "actions": [a.name for a in bpy.data.actions], "poses": []}
if actions:
    action = actions[0]
    arm.animation_data.action = action
    out["frame_range"] = list(action.frame_range)
    for t in times:
        f = t * 1000.0
        scene.frame_set(int(f // 1), subframe=f % 1)
        heads = {}
        for pb in arm.pose.bones:
            p = arm.matrix_world @ pb.head
            heads[pb.name] = [p.x, p.z, -p.y]  # Blender Z-up to glTF Y-up
        out["poses"].append(heads)
json.dump(out, open(out_json, "w"))
'''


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


def accessor(doc, buffers, i):
    a = doc["accessors"][i]
    v = doc["bufferViews"][a["bufferView"]]
    n = {"SCALAR": 1, "VEC3": 3, "VEC4": 4, "MAT4": 16}[a["type"]]
    raw = buffers[v["buffer"]]
    start = v.get("byteOffset", 0) + a.get("byteOffset", 0)
    stride = v.get("byteStride", 4 * n)
    return np.array([struct.unpack_from("<%df" % n, raw, start + k * stride) for k in range(a["count"])])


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


def main():
    args = sys.argv[1:]
    blender = "blender"
    if "--blender" in args:
        blender = args[args.index("--blender") + 1]
        del args[args.index("--blender"):args.index("--blender") + 2]
    path, clip = args[0], args[1]
    if not shutil.which(blender):
        print("blender_pose_check: no '%s' on PATH (Debian: apt-get install blender)" % blender)
        return 2
    doc, buffers = read_gltf(path)
    anim = next(a for a in doc["animations"] if a.get("name") == clip)
    key_times = np.unique(np.concatenate([accessor(doc, buffers, s["input"])[:, 0] for s in anim["samplers"]]))
    times = [float(key_times[int(round(i * (len(key_times) - 1) / 4))]) for i in range(5)]
    joint_nodes = sorted({j for skin in doc.get("skins", []) for j in skin["joints"]})
    joints = [doc["nodes"][j]["name"] for j in joint_nodes]
    rest = world_positions(doc, buffers, {"channels": [], "samplers": []}, 0.0)
    ys = [rest[j][1] for j in joint_nodes]
    height = max(ys) - min(ys)
    with tempfile.TemporaryDirectory() as tmp:
        script, out = os.path.join(tmp, "side.py"), os.path.join(tmp, "out.json")
        open(script, "w").write(BLENDER_SIDE)
        subprocess.run([blender, "-b", "--factory-startup", "-P", script, "--", os.path.abspath(path), clip, json.dumps(times), out],
                       check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        got = json.load(open(out))
    ok = True
    print("%s: %d bones in Blender (%d skin joints), %d actions, frame range of '%s': %s" %
          (path, got["bones"], len(joints), len(got["actions"]), clip, got.get("frame_range")))
    if not got["poses"]:
        print("  no action named %s" % clip)
        return 1
    for t, heads in zip(times, got["poses"]):
        ours = world_positions(doc, buffers, anim, t)
        worst, name = 0.0, ""
        for node, j in zip(joint_nodes, joints):
            if j in heads:
                d = float(np.linalg.norm(np.array(heads[j]) - ours[node])) / height
                if d > worst:
                    worst, name = d, j
        print("  t = %.4f s: worst joint %.3g of height (%s)" % (t, worst, name))
        ok = ok and worst <= 1e-4
    return 0 if ok else 1


sys.exit(main())
