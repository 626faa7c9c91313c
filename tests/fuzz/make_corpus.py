#!/usr/bin/env python3
"""Cuts the fuzz seed corpora from the bundled data (tests/data): small files that load, so the
fuzzer starts from inputs that reach the skeleton, bind pose and clip code, not only the first check.

  BVH   hierarchy + the first 3 motion rows of each bundled BVH
  glTF  skeleton, skin, inverse bind matrices and the first 2 animations cut to 3 keys per sampler
        (meshes, materials and images dropped), as .gltf with a data: URI and as .glb
  JSON  settings, mapping (written by `chainshift match` on the BVH seed, when build/chainshift
        exists) and armature files (corpus/armature: edits of the BVH seed cesiumman_walk_3frames.bvh,
        the rig fuzz_armature applies them to, each accepted by make_rig)
  FBX   made by Blender, not here: blender -b --factory-startup -P tests/fuzz/make_fbx_corpus.py
        (run from the repository root, after this script: it reads corpus/glb)

Run from anywhere: python3 tests/fuzz/make_corpus.py [path/to/chainshift]
"""
import base64
import json
import os
import struct
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "..", "data")
CORPUS = os.path.join(HERE, "corpus")
CSIZE = {5120: 1, 5121: 1, 5122: 2, 5123: 2, 5125: 4, 5126: 4}
NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}


def out(kind, name, data):
    os.makedirs(os.path.join(CORPUS, kind), exist_ok=True)
    with open(os.path.join(CORPUS, kind, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def cut_bvh(path, rows=3):
    text = open(path).read()
    head, motion = text.split("MOTION", 1)
    lines = [l for l in motion.strip().splitlines()]
    frame_time = next(l for l in lines if l.lower().startswith("frame time"))
    data = [l for l in lines[2:] if l.strip()][:rows]
    return head + "MOTION\nFrames: %d\n%s\n%s\n" % (len(data), frame_time, "\n".join(data))


def read_glb(path):
    b = open(path, "rb").read()
    n = struct.unpack_from("<I", b, 12)[0]
    doc = json.loads(b[20:20 + n])
    at = 20 + n
    binary = b[at + 8:at + 8 + struct.unpack_from("<I", b, at)[0]] if at < len(b) else b""
    return doc, binary


def trim(doc, binary, keys=3, animations=2):
    new_bin, views, accessors = bytearray(), [], []

    def copy(i, limit=None):
        a = doc["accessors"][i]
        v = doc["bufferViews"][a["bufferView"]]
        es = CSIZE[a["componentType"]] * NCOMP[a["type"]]
        stride = v.get("byteStride", es)
        count = a["count"] if limit is None else min(limit, a["count"])
        base = v.get("byteOffset", 0) + a.get("byteOffset", 0)
        data = b"".join(binary[base + k * stride:base + k * stride + es] for k in range(count))
        while len(new_bin) % 4:
            new_bin.append(0)
        views.append({"buffer": 0, "byteOffset": len(new_bin), "byteLength": len(data)})
        new_bin.extend(data)
        na = {"bufferView": len(views) - 1, "componentType": a["componentType"], "type": a["type"], "count": count}
        if a.get("normalized"):
            na["normalized"] = True
        if a["type"] == "SCALAR" and a["componentType"] == 5126:
            values = struct.unpack("<%df" % count, data)
            na["min"], na["max"] = [min(values)], [max(values)]
        accessors.append(na)
        return len(accessors) - 1

    nodes = []
    for n in doc["nodes"]:
        n = {k: v for k, v in n.items() if k not in ("mesh", "camera", "weights", "extensions", "extras")}
        nodes.append(n)
    skins = []
    for s in doc.get("skins", []):
        s = dict(s)
        if "inverseBindMatrices" in s:
            s["inverseBindMatrices"] = copy(s["inverseBindMatrices"])
        skins.append(s)
    anims = []
    for a in doc.get("animations", [])[:animations]:
        samplers = []
        for s in a["samplers"]:
            cubic = s.get("interpolation") == "CUBICSPLINE"
            samplers.append(dict(s, input=copy(s["input"], keys), output=copy(s["output"], keys * (3 if cubic else 1))))
        channels = [c for c in a["channels"] if c["target"].get("path") != "weights"]
        anims.append({"name": a.get("name", ""), "samplers": samplers, "channels": channels})
    while len(new_bin) % 4:
        new_bin.append(0)
    out_doc = {"asset": {"version": "2.0", "generator": "chainshift make_corpus.py"}, "nodes": nodes, "skins": skins,
               "animations": anims, "accessors": accessors, "bufferViews": views,
               "buffers": [{"byteLength": len(new_bin)}]}
    for key in ("scene", "scenes"):
        if key in doc:
            out_doc[key] = doc[key]
    return out_doc, bytes(new_bin)


def as_gltf(doc, binary):
    doc = json.loads(json.dumps(doc))
    doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(binary).decode()
    return json.dumps(doc, separators=(",", ":"))


def as_glb(doc, binary):
    text = json.dumps(doc, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)
    body = struct.pack("<II", len(text), 0x4E4F534A) + text + struct.pack("<II", len(binary), 0x004E4942) + binary
    return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body


def main():
    for name in ("cesiumman_walk.bvh", "fox_run.bvh", "cmu_01_01.bvh"):
        out("bvh", name.replace(".bvh", "_3frames.bvh"), cut_bvh(os.path.join(DATA, name)))
    cesium = json.load(open(os.path.join(DATA, "cesiumman", "CesiumMan.gltf")))
    sources = {"cesiumman": (cesium, open(os.path.join(DATA, "cesiumman", "CesiumMan_data.bin"), "rb").read()),
               "fox": read_glb(os.path.join(DATA, "Fox.glb")),
               "robot": read_glb(os.path.join(DATA, "RobotExpressive.glb"))}
    for name, (doc, binary) in sources.items():
        small, small_bin = trim(doc, binary)
        out("gltf", name + "_skeleton.gltf", as_gltf(small, small_bin))
        out("glb", name + "_skeleton.glb", as_glb(small, small_bin))
    out("settings", "defaults.json", json.dumps({"defaults": {"ik": "auto", "solver": "fabrik", "iterations": 10,
                                                               "tolerance": 0.001, "d": 0.5, "anchor": "auto"}}))
    out("settings", "full.json", json.dumps({
        "defaults": {"ik": "on", "solver": "ccd"}, "chains": {"leg.L": {"solver": "jacobian", "anchor": "floor"}},
        "root_motion": {"floor": "clip", "horizontal_scale": 1.0, "vertical_scale": 0.5, "in_place": False,
                        "foot_contact": True},
        "rest_alignment": "none", "fps": 30}))
    out("settings", "empty.json", "{}")
    rig = os.path.join(CORPUS, "bvh", "cesiumman_walk_3frames.bvh")
    out("mapping", "armature.json", json.dumps({"chains": [{"name": "spine", "root": "Skeleton_torso_joint_1",
                                                            "end": "Skeleton_neck_joint_2"}],
                                                "controls": [], "attach": {}, "rename": {}}))
    # Armature edits of the cesiumman BVH seed: hand chains, renamed automatic chains, a control bone
    # attached to a limb joint, and all of it at once.
    arm_l, arm_r = ["Skeleton_arm_joint_L__4_", "Skeleton_arm_joint_L__2_"], ["Skeleton_arm_joint_R", "Skeleton_arm_joint_R__3_"]
    hand = [{"name": "spine", "root": "Skeleton_torso_joint_1", "end": "Skeleton_neck_joint_2"},
            {"name": "arm.L", "root": arm_l[0], "end": arm_l[1]}, {"name": "arm.R", "root": arm_r[0], "end": arm_r[1]},
            {"name": "leg.L", "root": "leg_joint_L_1", "end": "leg_joint_L_5"},
            {"name": "leg.R", "root": "leg_joint_R_1", "end": "leg_joint_R_5"}]
    rename = {"Skeleton_arm_joint_L__4_": "arm.L", "Skeleton_arm_joint_R": "arm.R", "leg_joint_L_1": "leg.L",
              "leg_joint_R_1": "leg.R"}
    out("armature", "hand_chains.json", json.dumps({"chains": hand}))
    out("armature", "rename.json", json.dumps({"rename": rename}))
    out("armature", "controls.json", json.dumps({"controls": ["leg_joint_L_5"], "attach": {"leg_joint_R_5": "leg_joint_R_3"}}))
    out("armature", "all.json", json.dumps({"chains": hand[:3], "controls": ["Skeleton_neck_joint_2"],
                                            "attach": {"leg_joint_L_5": "leg_joint_L_3"}, "rename": {"arm.L": "left arm"}}))
    out("armature", "empty.json", "{}")
    exe = sys.argv[1] if len(sys.argv) > 1 else os.path.join(HERE, "..", "..", "build", "chainshift")
    if os.path.exists(exe):
        subprocess.run([exe, "match", rig, rig, "-o", os.path.join(CORPUS, "mapping", "self.json")], check=True,
                       stdout=subprocess.DEVNULL)


if __name__ == "__main__":
    main()
