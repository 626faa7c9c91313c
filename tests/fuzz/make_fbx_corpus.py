# Makes the FBX fuzz seeds (tests/fuzz/corpus/fbx) from the cut-down glTF skeletons of the .glb
# corpus (tests/fuzz/make_corpus.py) with Blender, as tests/data/fbx/make_fbx.py makes the FBX test
# data. Run from the repository root (Debian 12's Blender 3.4.1):
#
#   blender -b --factory-startup -P tests/fuzz/make_fbx_corpus.py
#
# For each skeleton it writes a binary FBX 7.4 <stem>_skeleton.fbx (metres, +Y up; fox also
# <stem>_skeleton_cm_z.fbx, centimetres, +Z up) and its ASCII copy <stem>_skeleton[_cm_z]_ascii.fbx (tests/data/fbx/fbx_to_ascii.py). Each holds the armature, the first
# animation baked at a few frames (constant curves simplified away) and, for CesiumMan, a mesh of one
# triangle per leaf bone weighted to it (a skin: Deformer/Cluster records with bind matrices, which
# the reader's bind-pose code reads). They stay under run.sh's -max_len (65536 bytes) and load (FuzzCorpus.EveryFbxSeedLoads).
import os
import subprocess
import sys

import numpy

if not hasattr(numpy, "bool"):
    numpy.bool = bool  # Blender 3.4's glTF importer uses numpy.bool, gone from Debian 12's numpy

import bpy

ROOT = os.getcwd()
GLB = os.path.join(ROOT, "tests", "fuzz", "corpus", "glb")
OUT = os.path.join(ROOT, "tests", "fuzz", "corpus", "fbx")
# (skeleton, skin): "leaves" weights a triangle to each bone without children (the reader's skeleton is
# the skinned bones and the nodes between them, so the whole tree), None writes the armature alone
# (the reader then takes the animated nodes). Skinning every bone would put the files over MAX_BYTES.
# A skin costs a Cluster and a bind-pose matrix per bone (Blender writes one for every bone), so the
# skinned CesiumMan keeps only its first KEEP_BONES bones (breadth first from the root).
# The third field writes centimetres and +Z up (as tests/data/fbx's *_cm_z.fbx), so the reader's
# unit and axis conversion is reached too.
SOURCES = [("cesiumman", "leaves", False), ("fox", None, False), ("fox", None, True)]
KEEP_BONES = 13
FPS = 24
FRAMES = 3  # baked keys per curve
MAX_BYTES = 65536


def keep_first_bones(armature, count):
    bpy.context.view_layer.objects.active = armature
    bpy.ops.object.mode_set(mode="EDIT")
    bones = armature.data.edit_bones
    order = [b for b in bones if b.parent is None]
    for b in order:
        order += [c for c in b.children if c not in order]
    for b in order[count:]:
        bones.remove(b)
    bpy.ops.object.mode_set(mode="OBJECT")


def skin_mesh(armature):
    """One small triangle per leaf bone at its head, weighted 1 to that bone, under an Armature modifier."""
    bones = [b for b in armature.data.bones if not b.children]
    verts, faces = [], []
    for i, b in enumerate(bones):
        h = armature.matrix_world @ b.head_local
        verts += [h, h + type(h)((0.01, 0, 0)), h + type(h)((0, 0.01, 0))]
        faces.append((3 * i, 3 * i + 1, 3 * i + 2))
    mesh = bpy.data.meshes.new("skin")
    mesh.from_pydata(verts, [], faces)
    obj = bpy.data.objects.new("skin", mesh)
    bpy.context.scene.collection.objects.link(obj)
    for i, b in enumerate(bones):
        obj.vertex_groups.new(name=b.name).add([3 * i, 3 * i + 1, 3 * i + 2], 1.0, "REPLACE")
    obj.parent = armature
    obj.modifiers.new("Armature", "ARMATURE").object = armature


def main():
    os.makedirs(OUT, exist_ok=True)
    for stem, skin, cm_z in SOURCES:
        bpy.ops.wm.read_factory_settings(use_empty=True)
        scene = bpy.context.scene
        scene.render.fps, scene.render.fps_base = FPS, 1.0
        bpy.ops.import_scene.gltf(filepath=os.path.join(GLB, stem + "_skeleton.glb"), guess_original_bind_pose=True,
                                  bone_heuristic="TEMPERANCE")
        armature = next(o for o in bpy.data.objects if o.type == "ARMATURE")
        actions = sorted(bpy.data.actions, key=lambda a: a.name)
        for a in actions[1:]:
            bpy.data.actions.remove(a)
        for obj in bpy.data.objects:
            if obj.animation_data:
                for track in list(obj.animation_data.nla_tracks):
                    obj.animation_data.nla_tracks.remove(track)
                obj.animation_data.action = actions[0] if obj == armature else None
        start = actions[0].frame_range[0]
        actions[0].use_frame_range = True
        actions[0].frame_start, actions[0].frame_end = start, start + FRAMES - 1
        scene.frame_start, scene.frame_end = int(start), int(start) + FRAMES - 1  # the range baked
        if skin:
            keep_first_bones(armature, KEEP_BONES)
            skin_mesh(armature)
        path = os.path.join(OUT, stem + ("_skeleton_cm_z.fbx" if cm_z else "_skeleton.fbx"))
        axes = (dict(axis_up="Z", axis_forward="-Y", apply_scale_options="FBX_SCALE_NONE") if cm_z else
                dict(axis_up="Y", axis_forward="-Z", apply_scale_options="FBX_SCALE_UNITS"))
        bpy.ops.export_scene.fbx(filepath=path, object_types={"ARMATURE", "MESH"}, use_mesh_modifiers=False,
                                 mesh_smooth_type="OFF", add_leaf_bones=False, use_armature_deform_only=False,
                                 bake_anim=True, bake_anim_use_all_bones=True, bake_anim_use_nla_strips=False,
                                 bake_anim_use_all_actions=False, bake_anim_force_startend_keying=False,
                                 bake_anim_step=1.0, bake_anim_simplify_factor=1.0, path_mode="STRIP",
                                 embed_textures=False, use_custom_props=False, apply_unit_scale=True, **axes)
        ascii_path = path[:-4] + "_ascii.fbx"
        subprocess.run(["python3", os.path.join(ROOT, "tests", "data", "fbx", "fbx_to_ascii.py"), path, ascii_path], check=True)
        for p in (path, ascii_path):
            size = os.path.getsize(p)
            print("make_fbx_corpus: wrote %s (%d bytes)%s" % (os.path.relpath(p, ROOT), size,
                                                               " OVER -max_len %d" % MAX_BYTES if size > MAX_BYTES else ""), flush=True)


main()
