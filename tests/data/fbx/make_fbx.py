# Converts bundled glTF characters and clips to FBX with Blender, for the FBX reader's ground-truth
# tests (tests/io/fbx_tests.cpp). Run from the repository root:
#
#   blender -b --factory-startup -P tests/data/fbx/make_fbx.py
#
# (Debian 12's Blender 3.4.1). For each source it writes, into tests/data/fbx/:
#   <stem>_m.fbx     binary FBX 7.4, metres, +Y up   (UnitScaleFactor 100, axes Y up / -Z forward)
#   <stem>_cm_z.fbx  binary FBX 7.4, centimetres, +Z up (UnitScaleFactor 1, axes Z up / -Y forward)
#   <stem>_<variant>_ascii.fbx  the same file as ASCII FBX 7.4 (fbx_to_ascii.py, plain python3)
# and appends to manifest.json the source glTF, the FBX file and the clips kept (name in the glTF;
# Blender names each take "<armature object>|<action>", the tests strip up to the last '|').
# Clips are cut to at most MAX_CLIPS per file and MAX_SECONDS each so the files stay small; the
# kept frames are the glTF's first ones. Blender writes binary FBX only: the ASCII copies are made by
# fbx_to_ascii.py from Blender's binary files, node for node (assimp's own ASCII exporter, `assimp
# export -ffbxa`, was tried: it re-derives the scene and writes the baked takes as 2 keys at 1 fps).
import json
import os
import subprocess
import sys

import numpy

if not hasattr(numpy, "bool"):
    numpy.bool = bool  # Blender 3.4's glTF importer uses numpy.bool, gone from Debian 12's numpy

import bpy

ROOT = os.getcwd()
OUT = os.path.join(ROOT, "tests", "data", "fbx")

# (source, stem, clips to keep (None: the first MAX_CLIPS), variants, the glTF's key rate: the rate
# Blender bakes at, so every baked key falls on a glTF key). Variants: "m" (metres, +Y up),
# "cm_z" (centimetres, +Z up); "+ascii" also writes the ASCII copy of that variant.
SOURCES = [
    ("tests/data/cesiumman/CesiumMan.gltf", "cesiumman", None, ["m+embed"], 24),
    ("tests/data/RobotExpressive.glb", "robot", ["Walking"], ["m"], 24),
    ("tests/data/Fox.glb", "fox", ["Run"], ["m+ascii", "cm_z"], 24),
    ("tests/data/kaykit_mannequin/manny_med_mod.gltf", "kaykit_mannequin", None, ["m"], 30),
    ("tests/data/KayKit_Rig_Medium_MovementBasic.glb", "kaykit_movement", ["Rig_Medium|Walking_A", "Rig_Medium|Running_A"],
     ["cm_z+ascii"], 30),
    ("tests/data/quaternius/Wolf.glb", "wolf", ["AnimalArmature|Gallop"], ["cm_z"], 24),
]
MAX_CLIPS = 2
MAX_SECONDS = 2.0
FPS = 30  # set per source by main()


def reset():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps = FPS
    scene.render.fps_base = 1.0


def import_gltf(path):
    bpy.ops.import_scene.gltf(filepath=path, guess_original_bind_pose=True, bone_heuristic="TEMPERANCE")


def gltf_clip_name(action_name):
    """The glTF animation an imported action came from, as chainshift's reader names it: Blender 3.4
    names actions "<animation>_<object>" and unnamed animations "Anim_<index>"."""
    for obj in bpy.data.objects:
        suffix = "_" + obj.name
        if obj.type == "ARMATURE" and action_name.endswith(suffix):
            action_name = action_name[: -len(suffix)]
            break
    if action_name.startswith("Anim_") and action_name[5:].isdigit():
        return "animation_" + action_name[5:]
    return action_name


def keep_clips(wanted):
    actions = sorted(bpy.data.actions, key=lambda a: a.name)
    if wanted is None:
        wanted = [gltf_clip_name(a.name) for a in actions][:MAX_CLIPS]
    kept = []
    for action in actions:
        if gltf_clip_name(action.name) not in wanted:
            bpy.data.actions.remove(action)
            continue
        start = action.frame_range[0]
        end = min(action.frame_range[1], start + MAX_SECONDS * FPS)
        for fcurve in action.fcurves:
            for key in list(fcurve.keyframe_points)[::-1]:
                if key.co[0] > end + 1e-3:
                    fcurve.keyframe_points.remove(key)
        action.use_frame_range = True
        action.frame_start, action.frame_end = start, end
        kept.append({"action": action.name, "gltf_clip": gltf_clip_name(action.name), "first_frame": start, "last_frame": end})
    # NLA tracks made by the importer would export the removed clips' strips: drop them.
    for obj in bpy.data.objects:
        if obj.animation_data:
            for track in list(obj.animation_data.nla_tracks):
                obj.animation_data.nla_tracks.remove(track)
            obj.animation_data.action = bpy.data.actions.get(kept[0]["action"]) if kept and obj.type == "ARMATURE" else None
    return kept


def export(path, cm_z_up, embed=False):
    common = dict(
        filepath=path,
        object_types={"ARMATURE", "MESH", "EMPTY"},
        use_mesh_modifiers=False,
        mesh_smooth_type="OFF",
        add_leaf_bones=False,
        use_armature_deform_only=False,
        bake_anim=True,
        bake_anim_use_all_bones=True,
        bake_anim_use_nla_strips=False,
        bake_anim_use_all_actions=True,
        bake_anim_force_startend_keying=True,
        bake_anim_step=1.0,
        bake_anim_simplify_factor=0.0,
        # "+embed" variants carry their textures inside the file (path_mode COPY with embedding, as
        # Mixamo's "FBX with embedded media"); the others reference none.
        path_mode="COPY" if embed else "STRIP",
        embed_textures=embed,
    )
    if cm_z_up:
        bpy.ops.export_scene.fbx(axis_up="Z", axis_forward="-Y", apply_unit_scale=True, apply_scale_options="FBX_SCALE_NONE", **common)
    else:
        bpy.ops.export_scene.fbx(axis_up="Y", axis_forward="-Z", apply_unit_scale=True, apply_scale_options="FBX_SCALE_UNITS", **common)


def main():
    only = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    manifest_path = os.path.join(OUT, "manifest.json")
    manifest = {"files": []}
    global FPS
    for source, stem, wanted, variants, fps in SOURCES:
        FPS = fps
        if only and stem not in only:
            continue
        for variant in variants:
            cm_z_up = variant.startswith("cm_z")
            reset()
            import_gltf(os.path.join(ROOT, source))
            kept = keep_clips(wanted)
            name = stem + ("_cm_z" if cm_z_up else "_m") + ".fbx"
            export(os.path.join(OUT, name), cm_z_up, "+embed" in variant)
            names = [name]
            if "+ascii" in variant:
                names.append(name[:-4] + "_ascii.fbx")
                subprocess.run(["python3", os.path.join(OUT, "fbx_to_ascii.py"), os.path.join(OUT, name), os.path.join(OUT, names[1])],
                               check=True)
            for n in names:
                manifest["files"].append({
                    "fbx": n,
                    "source": source,
                    "units": "cm" if cm_z_up else "m",
                    "up": "+Z" if cm_z_up else "+Y",
                    "clips": kept,
                    "max_seconds": MAX_SECONDS,
                    "fps": FPS,
                })
                print("make_fbx: wrote", n, "clips", [k["gltf_clip"] for k in kept], flush=True)
    if not only:
        with open(manifest_path, "w") as f:
            json.dump(manifest, f, indent=1)
            f.write("\n")


main()
