// The packed RetargetPlan as the GPU kernel reads it: one definition for both sides. Included by
// src/gpu/plan_pack.cpp (C++, which writes it) and shaders/retarget.comp (GLSL, through
// GL_GOOGLE_include_directive, which reads it); tests/gpu/plan_layout_tests.cpp packs plans and
// reads every field back through unpack_plan().
//
// Two arrays of 16-byte records hold every plan's tables, concatenated: plan_f (vec4) and plan_i
// (ivec4). A plan is addressed by the index of its header in plan_i. Every field is a plan field
// as compile_plan and apply_settings left it: the kernel resolves nothing itself.
//
// Only preprocessor macros, so that C++ and GLSL read the same text.
#ifndef CHAINSHIFT_PLAN_LAYOUT_H
#define CHAINSHIFT_PLAN_LAYOUT_H

// Sizes the kernel's private arrays hold.
#define CS_MAX_JOINTS 128      // per character
#define CS_MAX_CHAIN_NODES 32  // per IK chain

// ---- plan_i: the header, CS_HEADER_SLOTS ivec4 ----
#define CS_HEADER_SLOTS 6
#define CS_H_COUNTS 0  // (source joints, target joints, target pelvis, source pelvis)
#define CS_H_SIZES 1   // (flags, IK chain count, control count, source foot count)
#define CS_H_BASE0 2   // (target foot count, float header (f), source joints (i), target joints (i))
#define CS_H_BASE1 3   // (IK chains (i), controls (i), IK joints (i), source feet (i))
#define CS_H_BASE2 4   // (target feet (i), source joints (f), target joints (f), IK chains (f))
#define CS_H_BASE3 5   // (controls (f), source foot rest heights (f), target foot rest heights (f), 0)

// Flags (CS_H_SIZES.x): RetargetPlan::same_rig and RetargetPlan::root_rules.
#define CS_FLAG_SAME_RIG 1
#define CS_FLAG_IN_PLACE 2
#define CS_FLAG_FOOT_CONTACT 4

// ---- plan_f: the float header, CS_FLOAT_HEADER_SLOTS vec4 ----
#define CS_FLOAT_HEADER_SLOTS 12
#define CS_F_SOURCE_TO_TARGET 0  // quaternion (x, y, z, w)
#define CS_F_SOURCE_ORIGIN 1     // (source origin, height ratio)
#define CS_F_TARGET_ORIGIN 2     // (target origin, pelvis ratio)
#define CS_F_SOURCE_PELVIS 3     // (source pelvis rest, source floor)
#define CS_F_TARGET_PELVIS 4     // (target pelvis rest, target floor)
#define CS_F_SOURCE_UP 5         // (source up, root_rules.horizontal_scale)
#define CS_F_TARGET_UP 6         // (target up, root_rules.vertical_scale)
#define CS_F_TARGET_ANCESTOR 7   // four columns of target_ancestor[0]
#define CS_F_HIP_LINE 11         // (pelvis_hip_line, pelvis_roll_scale)

// ---- per source joint ----
#define CS_SOURCE_I_SLOTS 1  // (parent, FK used 0|1: in RetargetPlan::source_fk_joints, 0, 0)
#define CS_SOURCE_F_SLOTS 2  // source_bind_inverse (x, y, z, w); (source_rest_translation, 0)

// ---- per target joint ----
// i: (parent, driver, chord_to, preorder); (preorder end, subtree last, world late, world used);
//    (chord_from_next, chord_to_next, 0, 0)
#define CS_TARGET_I_SLOTS 3
// f: (rest translation, chord_from_t); rest rotation; (rest scale, 0); (chord_rest, chord_to_t); post
#define CS_TARGET_F_SLOTS 5

// ---- per IK chain (the chains that solve, in the plan's order) ----
// i: (first, count, source root, source end); (virtual control, iterations, anchor, solve 0|1);
//    (solver, target toe, source toe, 0): the toes when ChainSettings::toe_floor is on, else -1
#define CS_CHAIN_I_SLOTS 3
// f: (length ratio, source end rest height, target end rest height, d);
//    (tolerance, source toe ground, target toe rest height, 0)
#define CS_CHAIN_F_SLOTS 2
#define CS_ANCHOR_RELATIVE 0
#define CS_ANCHOR_WORLD 1
#define CS_ANCHOR_FLOOR 2
#define CS_ANCHOR_CONTACT 3
#define CS_SOLVER_FABRIK 0
#define CS_SOLVER_CCD 1
#define CS_SOLVER_JACOBIAN 2

// ---- per control joint ----
#define CS_CONTROL_I_SLOTS 1  // (joint, limb, 0, 0)
#define CS_CONTROL_F_SLOTS 4  // the four columns of rest_relative

// IK joints, source feet and target feet: four ints per ivec4; the feet's rest heights (in the
// feet's order): four floats per vec4.

// ---- kernel variants: the features a pipeline's code holds (specialization constant 1) ----
// lavapipe runs both sides of every branch (lanes masked off, no jump), so code a plan never needs
// still costs it: the host builds one pipeline per set of features its plans use, and the kernel
// leaves out the rest at pipeline creation. CS_FEATURES_ALL is the kernel that runs any plan.
#define CS_FEATURE_SAME_RIG 1      // RetargetPlan::same_rig: same-rig translation offsets
#define CS_FEATURE_FOOT_CONTACT 2  // root_rules.foot_contact: grounding the feet
#define CS_FEATURE_PLANT 4         // a job with a plant table
#define CS_FEATURE_CONTROLS 8      // control joints
#define CS_FEATURE_FABRIK 16       // a solving chain of each solver
#define CS_FEATURE_CCD 32
#define CS_FEATURE_JACOBIAN 64
#define CS_FEATURE_IK (CS_FEATURE_FABRIK | CS_FEATURE_CCD | CS_FEATURE_JACOBIAN)
#define CS_FEATURES_ALL 127

// ---- the batch: per job, CS_JOB_SLOTS ivec4 ----
// (plan header, source transform base, output transform base, first workgroup);
// (frame count, source ancestor base, plant base or CS_NO_PLANT, 0)
#define CS_JOB_SLOTS 2
// Planting (plant_targets() of the job's frames, its chains reduced to those the plan packs): per
// frame of the job, per packed IK chain, one vec4 (landing point, weight) from the plant base on,
// then one vec4 (the body's shift before IK, 0): chain count + 1 vec4 per frame. A job whose
// contacts plant nothing has no table.
#define CS_NO_PLANT (-1)
// Source and output poses: per joint per frame, CS_TRANSFORM_SLOTS vec4: (T, 0), R (x, y, z, w), (S, 0).
#define CS_TRANSFORM_SLOTS 3

#endif
