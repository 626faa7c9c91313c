"""Test rigs for "offsets that are not bones" (issue 11 item 4), made from rigify_human.glb.

    /usr/bin/python3 tests/data/make_offset_rigs.py        # rewrites the two files below

rigify_floor_thighs.glb
    rigify_human with a new joint `root` at the floor, under the armature node: the parent of
    `spine` (the pelvis) and of both thighs, which hang from it, 0.9 m away, instead of from the
    pelvis. Rest pose, skin and motion are the original's in world space (every key of the three
    moved joints is recomputed from the original's world transforms), so a retarget onto it must
    put every original joint where a retarget onto rigify_human puts it.
rigify_renamed_long_legs.glb
    The same rig with every joint renamed `j00` ... `j67` (no side or anatomy in any name) and
    re-proportioned: bones below the thighs 15 % longer (the pelvis and thighs rise with them, so
    the feet stay on the floor), bones below the upper arms 10 % shorter.
    `rigify_renamed_long_legs.names.json` maps each new name to the original one.

Only the standard library and numpy (Debian's python3-numpy). The output is deterministic.
"""
import json
import os
import struct
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.path.join(HERE, "rigify_human.glb")


def read_glb(path):
    data = open(path, "rb").read()
    magic, _, _ = struct.unpack("<4sII", data[:12])
    assert magic == b"glTF"
    off = 12
    doc, binary = None, b""
    while off < len(data):
        length, kind = struct.unpack("<II", data[off:off + 8])
        chunk = data[off + 8:off + 8 + length]
        if kind == 0x4E4F534A:
            doc = json.loads(chunk)
        elif kind == 0x004E4942:
            binary = bytes(chunk)
        off += 8 + length
    return doc, bytearray(binary)


def write_glb(path, doc, binary):
    while len(binary) % 4:
        binary.append(0)
    doc["buffers"] = [{"byteLength": len(binary)}]
    text = json.dumps(doc, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)
    out = struct.pack("<4sII", b"glTF", 2, 12 + 8 + len(text) + 8 + len(binary))
    out += struct.pack("<II", len(text), 0x4E4F534A) + text
    out += struct.pack("<II", len(binary), 0x004E4942) + bytes(binary)
    open(path, "wb").write(out)


COMPONENTS = {"SCALAR": 1, "VEC3": 3, "VEC4": 4, "MAT4": 16}


def accessor(doc, binary, index):
    a = doc["accessors"][index]
    assert a["componentType"] == 5126, "float accessors only"
    view = doc["bufferViews"][a["bufferView"]]
    n = COMPONENTS[a["type"]]
    start = view.get("byteOffset", 0) + a.get("byteOffset", 0)
    stride = view.get("byteStride", 4 * n)
    rows = [np.frombuffer(binary, np.float32, n, start + k * stride) for k in range(a["count"])]
    return np.array(rows, dtype=np.float64)


def add_accessor(doc, binary, values, kind):
    values = np.asarray(values, dtype=np.float32).reshape(len(values), COMPONENTS[kind])
    while len(binary) % 4:
        binary.append(0)
    offset = len(binary)
    binary.extend(values.tobytes())
    doc["bufferViews"].append({"buffer": 0, "byteOffset": offset, "byteLength": values.nbytes})
    a = {"bufferView": len(doc["bufferViews"]) - 1, "componentType": 5126, "count": len(values), "type": kind}
    if kind != "MAT4":
        a["min"] = [float(x) for x in values.min(axis=0)]
        a["max"] = [float(x) for x in values.max(axis=0)]
    doc["accessors"].append(a)
    return len(doc["accessors"]) - 1


def quat_to_mat(q):
    x, y, z, w = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def mat_to_quat(m):
    t = np.trace(m)
    if t > 0:
        s = 0.5 / np.sqrt(t + 1.0)
        q = np.array([(m[2, 1] - m[1, 2]) * s, (m[0, 2] - m[2, 0]) * s, (m[1, 0] - m[0, 1]) * s, 0.25 / s])
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        q = np.zeros(4)
        q[i] = 0.25 * s
        q[j] = (m[j, i] + m[i, j]) / s
        q[k] = (m[k, i] + m[i, k]) / s
        q[3] = (m[k, j] - m[j, k]) / s
    return q / np.linalg.norm(q)


def trs(t, r, s):
    m = np.eye(4)
    m[:3, :3] = quat_to_mat(np.asarray(r, float)) * np.asarray(s, float)
    m[:3, 3] = t
    return m


def decompose(m):
    t = m[:3, 3].copy()
    s = np.linalg.norm(m[:3, :3], axis=0)
    return t, mat_to_quat(m[:3, :3] / s), s


def node_trs(n):
    return (np.array(n.get("translation", [0, 0, 0]), float), np.array(n.get("rotation", [0, 0, 0, 1]), float),
            np.array(n.get("scale", [1, 1, 1]), float))


def parents_of(doc):
    parent = {}
    for i, n in enumerate(doc["nodes"]):
        for c in n.get("children", []):
            parent[c] = i
    return parent


def world(doc, local):
    """World matrices of every node from per-node local matrices."""
    parent = parents_of(doc)
    out = {}

    def get(i):
        if i not in out:
            out[i] = (get(parent[i]) if i in parent else np.eye(4)) @ local[i]
        return out[i]

    for i in range(len(doc["nodes"])):
        get(i)
    return out


def key_locals(doc, binary):
    """Per key time (all channels share one input of 49 keys), every node's local matrix."""
    anim = doc["animations"][0]
    times = None
    value = {}
    for ch in anim["channels"]:
        sampler = anim["samplers"][ch["sampler"]]
        t = accessor(doc, binary, sampler["input"])[:, 0]
        times = t if times is None else times
        assert np.allclose(t, times), "one key time line"
        value[(ch["target"]["node"], ch["target"]["path"])] = accessor(doc, binary, sampler["output"])
    frames = []
    for k in range(len(times)):
        local = {}
        for i, n in enumerate(doc["nodes"]):
            t, r, s = node_trs(n)
            t = value[(i, "translation")][k] if (i, "translation") in value else t
            r = value[(i, "rotation")][k] if (i, "rotation") in value else r
            s = value[(i, "scale")][k] if (i, "scale") in value else s
            local[i] = trs(t, r, s)
        frames.append(local)
    return times, frames


def set_channels(doc, binary, node, locals_per_key):
    """Replaces node's translation/rotation/scale outputs with the given local matrices."""
    anim = doc["animations"][0]
    parts = [decompose(m) for m in locals_per_key]
    q = [p[1] for p in parts]
    for k in range(1, len(q)):  # keep the quaternion sign continuous for linear interpolation
        if np.dot(q[k], q[k - 1]) < 0:
            q[k] = -q[k]
    data = {"translation": ([p[0] for p in parts], "VEC3"), "rotation": (q, "VEC4"), "scale": ([p[2] for p in parts], "VEC3")}
    for ch in anim["channels"]:
        if ch["target"]["node"] == node:
            values, kind = data[ch["target"]["path"]]
            anim["samplers"][ch["sampler"]]["output"] = add_accessor(doc, binary, values, kind)


def set_rest(doc, node, m):
    t, r, s = decompose(m)
    n = doc["nodes"][node]
    n["translation"], n["rotation"], n["scale"] = [float(x) for x in t], [float(x) for x in r], [float(x) for x in s]


def rewrite_inverse_binds(doc, binary):
    skin = doc["skins"][0]
    rest = world(doc, {i: trs(*node_trs(n)) for i, n in enumerate(doc["nodes"])})
    skin["inverseBindMatrices"] = add_accessor(doc, binary, [np.linalg.inv(rest[j]).T.reshape(16) for j in skin["joints"]], "MAT4")


def find(doc, name):
    return next(i for i, n in enumerate(doc["nodes"]) if n.get("name") == name)


def floor_thighs(doc, binary):
    """Adds `root` at the floor under the armature node; spine and both thighs hang from it."""
    parent = parents_of(doc)
    spine, thighs = find(doc, "spine"), [find(doc, "thigh.L"), find(doc, "thigh.R")]
    armature = parent[spine]
    times, frames = key_locals(doc, binary)
    old_world = [world(doc, f) for f in frames]
    rest_world = world(doc, {i: trs(*node_trs(n)) for i, n in enumerate(doc["nodes"])})
    # The new joint: at the floor straight below the pelvis, axes of the armature node.
    root_world = rest_world[armature].copy()
    pelvis = rest_world[spine][:3, 3]
    root_world[:3, 3] = [pelvis[0], 0.0, pelvis[2]]
    root_local = np.linalg.inv(rest_world[armature]) @ root_world
    doc["nodes"].append({"name": "root"})
    root = len(doc["nodes"]) - 1
    set_rest(doc, root, root_local)
    for p in set(parent[j] for j in [spine] + thighs):
        doc["nodes"][p]["children"] = [c for c in doc["nodes"][p]["children"] if c not in [spine] + thighs]
    doc["nodes"][armature]["children"].append(root)
    doc["nodes"][root]["children"] = [spine] + thighs
    for j in [spine] + thighs:
        set_rest(doc, j, np.linalg.inv(root_world) @ rest_world[j])
        set_channels(doc, binary, j, [np.linalg.inv(root_world) @ w[j] for w in old_world])
    skin = doc["skins"][0]
    skin["joints"] = [root] + skin["joints"]
    rewrite_inverse_binds(doc, binary)
    # The joint indices of the skinned mesh shift by one (root is joint 0).
    for mesh in doc["meshes"]:
        for prim in mesh["primitives"]:
            a = prim["attributes"].get("JOINTS_0")
            if a is None:
                continue
            acc = doc["accessors"][a]
            view = doc["bufferViews"][acc["bufferView"]]
            dtype = {5121: np.uint8, 5123: np.uint16}[acc["componentType"]]
            start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
            stride = view.get("byteStride", 4 * np.dtype(dtype).itemsize)
            for k in range(acc["count"]):
                v = np.frombuffer(binary, dtype, 4, start + k * stride).copy() + 1
                binary[start + k * stride:start + k * stride + v.nbytes] = v.astype(dtype).tobytes()
    return doc, binary


def renamed_long_legs(doc, binary):
    """Renames every joint j00.. (skin order) and scales bone offsets below thighs and upper arms."""
    skin = doc["skins"][0]
    parent = parents_of(doc)
    original = {}

    def below(j, name):
        while j in parent:
            j = parent[j]
            if doc["nodes"][j].get("name") == name:
                return True
        return False

    scale = {}
    for j in skin["joints"]:
        n = doc["nodes"][j]["name"]
        scale[j] = 1.15 if below(j, "thigh.L") or below(j, "thigh.R") else 0.9 if below(j, "upper_arm.L") or below(j, "upper_arm.R") else 1.0
    anim = doc["animations"][0]
    for j, f in scale.items():
        if f == 1.0:
            continue
        n = doc["nodes"][j]
        n["translation"] = [float(x) * f for x in n.get("translation", [0, 0, 0])]
        for ch in anim["channels"]:
            if ch["target"]["node"] == j and ch["target"]["path"] == "translation":
                sampler = anim["samplers"][ch["sampler"]]
                sampler["output"] = add_accessor(doc, binary, accessor(doc, binary, sampler["output"]) * f, "VEC3")
    # The longer legs still stand on the floor: the pelvis and the thighs rise with them (they hang
    # from the root at the floor, so their offsets from it grow by the legs' extra length).
    rest = world(doc, {i: trs(*node_trs(n)) for i, n in enumerate(doc["nodes"])})
    root = find(doc, "root")
    lifted = [find(doc, "spine"), find(doc, "thigh.L"), find(doc, "thigh.R")]
    legs = [j for j in skin["joints"] if below(j, "thigh.L") or below(j, "thigh.R")]
    thigh_height = rest[find(doc, "thigh.L")][1, 3]
    lowest_leg = min(rest[j][1, 3] for j in legs)
    rise = (thigh_height - lowest_leg) - (thigh_height - lowest_leg) / 1.15  # what 15 % added below the hip
    shift = np.linalg.inv(rest[root][:3, :3]) @ np.array([0.0, rise, 0.0])
    for j in lifted:
        n = doc["nodes"][j]
        n["translation"] = [float(x) for x in np.array(n["translation"]) + shift]
        for ch in anim["channels"]:
            if ch["target"]["node"] == j and ch["target"]["path"] == "translation":
                sampler = anim["samplers"][ch["sampler"]]
                sampler["output"] = add_accessor(doc, binary, accessor(doc, binary, sampler["output"]) + shift, "VEC3")
    for k, j in enumerate(skin["joints"]):
        new = "j%02d" % k
        original[new] = doc["nodes"][j]["name"]
        doc["nodes"][j]["name"] = new
    rewrite_inverse_binds(doc, binary)
    return doc, binary, original


def main():
    doc, binary = read_glb(SOURCE)
    doc, binary = floor_thighs(doc, binary)
    doc["asset"]["generator"] = "chainshift tests/data/make_offset_rigs.py from rigify_human.glb"
    write_glb(os.path.join(HERE, "rigify_floor_thighs.glb"), json.loads(json.dumps(doc)), bytearray(binary))
    doc2, binary2, names = renamed_long_legs(doc, binary)
    write_glb(os.path.join(HERE, "rigify_renamed_long_legs.glb"), doc2, binary2)
    with open(os.path.join(HERE, "rigify_renamed_long_legs.names.json"), "w") as f:
        json.dump(names, f, indent=0, sort_keys=True)
        f.write("\n")
    print("wrote rigify_floor_thighs.glb, rigify_renamed_long_legs.glb and its names file", file=sys.stderr)


if __name__ == "__main__":
    main()
