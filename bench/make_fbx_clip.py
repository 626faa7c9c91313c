# Converts a BVH clip to binary FBX with Blender, for the reader benchmark (bench/readers.cpp):
#   blender -b --factory-startup -P bench/make_fbx_clip.py -- IN.bvh OUT.fbx
# Every frame is baked (no key reduction), no leaf bones are added.
import builtins
import sys

_open = builtins.open


def _open_without_u(file, mode="r", *args, **kwargs):
    return _open(file, mode.replace("U", ""), *args, **kwargs)


builtins.open = _open_without_u  # Blender 3.4's BVH importer opens with mode 'rU', gone in Python 3.11

import bpy  # noqa: E402

src, dst = sys.argv[sys.argv.index("--") + 1:][:2]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_anim.bvh(filepath=src, update_scene_fps=True, update_scene_duration=True)
bpy.ops.export_scene.fbx(filepath=dst, object_types={"ARMATURE"}, add_leaf_bones=False, bake_anim=True,
                         bake_anim_use_all_actions=False, bake_anim_use_nla_strips=False,
                         bake_anim_simplify_factor=0.0, bake_anim_force_startend_keying=True)
