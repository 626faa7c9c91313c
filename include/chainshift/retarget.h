// The retargeter (docs/method.md §4-§6): settings, the compiled RetargetPlan, and the CPU evaluation.
//
// Flow: (source Rig, target Rig, ChainMapping, RetargetSettings) --compile_plan--> RetargetPlan
// (flat, immutable); RetargetPlan + source local poses --CpuRetargeter--> target local poses.
// All positions are world space of the respective file; tolerances are fractions of height.
#pragma once

#include <map>
#include <optional>
#include <span>
#include <cstdint>
#include <string>
#include <vector>

#include "chainshift/clip.h"
#include "chainshift/contacts.h"
#include "chainshift/error.h"
#include "chainshift/ik.h"
#include "chainshift/matching.h"

namespace chainshift {

// Where an IK goal is anchored (docs/method.md §5). kRelative: this frame's target chain root plus the
// source's root-to-end offset, scaled (the method's goal); kWorld: the source end's world point
// carried over by the canonical frames, scaled about the chain root; kFloor: as kRelative
// horizontally, but the height above the target's floor is the source end's height above the
// source's floor, scaled like the pelvis, so feet that touch the source's floor touch the target's.
// kContact (beyond the method): the goal is where imitation puts the chain's end, so the chain keeps
// its imitated pose, except while the source's foot is in contact: then the foot stays where it
// landed (planting), blended in and out. kAuto: kContact (chosen by the quality table, README).
enum class Anchor { kAuto, kRelative, kWorld, kFloor, kContact };
// kAuto: IK on the legs (chains that reach the ground, docs/method.md §4's leg rule), where foot contacts
// matter and proportions allow it; off elsewhere, where imitation keeps the source's limb directions.
enum class IkMode { kAuto, kOn, kOff };
enum class FloorMode { kAuto, kWorld, kClip };
enum class RestAlignment { kAlign, kNone };

// Per-chain IK and scaling settings (docs/method.md §5).
struct ChainSettings {
  IkMode ik = IkMode::kAuto;
  Solver solver = Solver::kFabrik;
  int iterations = 16;
  float tolerance = 1e-4f;  // fraction of the chain length
  float d = 1.0f;           // 0: keep the source's offset (relative to height); 1: scale it to the target's proportions
  Anchor anchor = Anchor::kAuto;
  // Planting (issue 12): while the source's foot at this chain's end is in contact, the goal stays
  // where the foot landed (horizontally), blended in and out over `blend_frames` frames. Needs the
  // clip's contacts (retarget_clip's `contacts`); only for chains that solve.
  bool plant = true;
  int blend_frames = 4;
  // Toes follow the floor (issue 12; off by default): while planted, the foot turns about the ankle
  // in the vertical plane through it so that the toe joint is as high above the floor, from its rest
  // height, as the source's toe is (scaled), blended by the plant's weight. Imitation copies the
  // source foot's direction; where the ankles stand at other heights above the toes (CesiumMan's 5 %
  // of height, CMU's 3 %) the toe then hangs 4-5 % of height above the floor. On, the evaluator's
  // foot segment (ankle to toe) follows the floor instead of the source's direction.
  bool toe_floor = false;
};

struct RootMotionSettings {
  FloorMode floor = FloorMode::kAuto;
  float horizontal_scale = 1.0f;
  float vertical_scale = 1.0f;
  bool in_place = false;  // drop the horizontal displacement
  // Foot contact (beyond docs/method.md §4's pelvis rule): after imitation, move the pelvis vertically so the
  // target's lowest foot joint, measured from its own rest height, is as high above its floor as the
  // source's lowest foot joint (from its rest height) is above the source's floor (scaled like the
  // pelvis). Different foot anatomy (CMU's toe joint is the ball
  // of the foot, CesiumMan's sits under the ankle) otherwise leaves a target floating or sinking by
  // 5-10 % of its height. Not applied between two files of the same rig, where the pelvis rule is exact.
  bool foot_contact = true;
  // Planted feet carry the body (beyond the method): while feet are planted the pelvis moves
  // horizontally by the planted feet's weighted mean distance from where they landed, so a held foot
  // is reached by moving the body rather than by bending the leg; each new contact lands where the
  // moved body puts the foot, and the move fades (half-life 0.25 s) while no foot is planted. The
  // path then follows the target's own strides instead of the source's scaled one.
  bool follow_plants = true;
  // Hips level with the legs (beyond the method): a target whose hips stand further apart for its
  // legs' length than the source's (by more than 1.25x) tilts its pelvis sideways by less, so that
  // the step between its hips is what its legs take up as the source's did (RetargetPlan::
  // pelvis_roll_scale). Without it a wide-hipped robot copies a walker's 5 deg sway, lifts one hip
  // 0.04 of its height and stands on one foot. Off: the pelvis turns exactly as the source's.
  bool level_hips = true;
};

struct RetargetSettings {
  ContactSettings contacts;  // foot contact detection on the source (chainshift/contacts.h)
  // Per source clip name: contacts given by hand, used instead of detection for that clip.
  std::map<std::string, std::vector<GivenContact>> given_contacts;
  ChainSettings defaults;
  std::map<std::string, ChainSettings> chains;  // per target chain name, fully resolved
  RootMotionSettings root;
  RestAlignment alignment = RestAlignment::kAlign;
  float fps = 0.0f;  // output rate; 0 = the source clip's own frame times

  const ChainSettings& for_chain(const std::string& name) const {
    auto it = chains.find(name);
    return it == chains.end() ? defaults : it->second;
  }
};

// Joint indexing for one matched chain pair (docs/method.md §4): target node i takes source node
// source_node[i]; nodes are runs of coincident joints, represented by their distal joint.
struct JointPairing {
  std::vector<std::vector<int>> target_nodes;  // joints per node (virtual end included as its own node)
  std::vector<std::vector<int>> source_nodes;
  std::vector<int> source_node;                // per target node: index into source_nodes
  int target_ankle = -1, source_ankle = -1;    // node indices when both chains are legs
  // Per target node: 0 when it is left undriven (keeps its rest local transform): a clavicle of an
  // arm whose source has none (the source's first node is already its shoulder).
  std::vector<std::uint8_t> driven;
  // Node coordinates along each chain, as the pairing compared them (nondecreasing).
  std::vector<float> target_x, source_x;
  bool anchored = false;  // legs, arms and hips: coordinates pieced between anchor joints
  bool trailing = false;  // both chains point backward from their first node to their last (tails)
};

JointPairing pair_joints(const Rig& source, int source_chain, const Rig& target, int target_chain);

// The unmatched target chains a matched chain pairs through, root side first, or none. When the
// target's chains between two matched ones are split where the source's are not (a branch: rigify's
// spine splits at the shoulders into spine.001-003 and spine.004-006, the Trex's Hips..Head does not,
// its arms hang from the body), the unmatched chains straight above the matched one, up to a matched
// chain whose source is the parent chain of this one's source, are paired with it as one chain.
std::vector<int> bridged_chains(const Rig& source, const Rig& target, const ChainMapping& mapping, int target_chain);

// Everything per (source, target, mapping, settings) that a frame evaluation needs, in flat tables.
struct RetargetPlan {
  int source_joints = 0, target_joints = 0;
  std::vector<int> source_parents, target_parents;
  std::vector<Transform> target_rest_local;  // undriven joints keep this
  std::vector<glm::mat4> target_ancestor;    // W_anc of the target (one entry; the target's ancestors never move)

  // Per target joint.
  std::vector<int> driver;        // source joint whose rest-relative rotation drives it, or -1
  std::vector<int> chord_to;      // source joint the chord from the driver goes to, or -1
  std::vector<glm::vec3> chord_rest;        // source rest chord (world), when chord_to >= 0
  // The chord's ends may lie between two source joints, at the target joints' places along the
  // chain (the source's polyline resampled at the target's node coordinates): from = P(driver,
  // chord_from_next, chord_from_t), to = P(chord_to, chord_to_next, chord_to_t), P(a, b, t) =
  // a + t (b - a) in the source's world; next -1 (and t 0): the joint itself.
  std::vector<int> chord_from_next, chord_to_next;
  std::vector<float> chord_from_t, chord_to_t;
  std::vector<glm::quat> post;    // M^-1 * A_j * Rot(B_j): Rot(G_j) = M * Delta' * post[j]
  std::vector<glm::quat> source_bind_inverse;  // per source joint: Rot(B_s)^-1
  // Same rig in two files (same joint names and hierarchy, proportional rest poses): driven joints
  // also take the source's local translation offsets from rest (CesiumMan's clip moves its limb
  // roots by millimetres), mapped into the target's frames and scaled by height. Otherwise the
  // target keeps its own translations.
  bool same_rig = false;
  std::vector<glm::vec3> source_rest_translation;  // per source joint
  glm::quat source_to_target{1, 0, 0, 0};   // M: source world -> target world rotation (canonical frames)
  float height_ratio = 1.0f;                // target height / source height
  glm::vec3 source_origin{0.0f}, target_origin{0.0f};  // canonical-frame origins (world)

  // Root motion.
  int source_pelvis = 0, target_pelvis = 0;
  glm::vec3 source_pelvis_rest{0.0f}, target_pelvis_rest{0.0f};
  glm::vec3 source_up{0, 1, 0}, target_up{0, 1, 0};
  float pelvis_ratio = 1.0f;
  float source_floor = 0.0f, target_floor = 0.0f;  // heights along up, world units
  glm::mat4 target_pelvis_parent_rest{1.0f};       // world transform of the pelvis's parent at rest
  // Hip roll: a pelvis whose hips stand further apart for its legs' length than the source's tilts
  // sideways by less (the sine of the tilt scaled by pelvis_roll_scale), so the vertical step
  // between its hips is what its legs can take up as the source's legs did. 1 keeps the source's
  // tilt. pelvis_hip_line: right hip to left hip at rest, in the pelvis's bind frame.
  float pelvis_roll_scale = 1.0f;
  glm::vec3 pelvis_hip_line{0.0f};
  // The feet that stand: every leg's ankle (and a virtual end that stands for its foot), with each
  // one's rest height above its character's lowest rest joint. Foot contact measures each from its
  // own rest height, so a chibi ankle at 12 % of height and a human one at 5 % both stand. The ankle,
  // not the toes: toe joints sit at different places of the foot from rig to rig (CMU's is the ball
  // of the foot), the ankle means the same on every leg (docs/method.md, foot contact).
  std::vector<int> source_feet, target_feet;
  std::vector<float> source_foot_rest, target_foot_rest;
  // The source joints whose contacts are found (detect_contacts): every leg's ankle and the joints
  // below it (toes), and a virtual end.
  std::vector<int> source_contact_joints;

  // IK chains, hierarchy order.
  struct IkChain {
    std::string name;
    int first = 0, count = 0;  // into ik_joints: the target chain's nodes (virtual end last)
    int source_root = 0, source_end = 0;
    float length_ratio = 1.0f;  // (|C_t| / h_t) / (|C_s| / h_s)
    bool leg = false;  // the target chain is a leg (IkMode::kAuto solves it)
    // Rest heights of the goal joints above each character's lowest rest joint (the floor anchor
    // moves the target's by the source's change from rest, scaled like the pelvis).
    float source_end_rest_height = 0.0f, target_end_rest_height = 0.0f;
    // A leg's toe (the joint below the goal joint, the target's a child of it) on each side, or -1
    // (ChainSettings::toe_floor): the target's rest height above its lowest rest joint, and the
    // source toe's own ground, a height along the source's up (world units): the 5th percentile of
    // its height over the clip (a BVH's T-pose foot need not rest flat), or without a clip the
    // source's floor plus its rest height.
    int target_toe = -1, source_toe = -1;
    float source_toe_ground = 0.0f, target_toe_rest_height = 0.0f;
    bool virtual_end = false;
    int virtual_control = -1;  // the control (index into controls) whose joint is the virtual end, or -1

    // Resolved from the ChainSettings by apply_settings(): what a frame executes.
    bool solve = false;  // IK on (IkMode::kAuto: a leg, except between two files of one rig)
    Solver solver = Solver::kFabrik;
    int iterations = 16;
    float tolerance = 1e-4f;
    float d = 1.0f;
    Anchor anchor = Anchor::kRelative;  // never kAuto
    bool plant = false;  // solves, and planting is on for it
    int blend_frames = 4;
    bool toe_floor = false;  // plants, has toes on both sides, and ChainSettings::toe_floor
  };
  std::vector<IkChain> ik_chains;
  std::vector<int> ik_joints;

  // IK-style control joints: joint follows limb with the rest relative transform.
  struct Control {
    int joint = 0, limb = 0;
    glm::mat4 rest_relative{1.0f};  // B_limb^-1 * B_joint
  };
  std::vector<Control> controls;
  // Limbs attached across an offset that is no bone (Armature::attach_parent): after imitation,
  // `joint` is moved, without turning, to where it sits at rest relative to `to` (its position
  // `offset` in `to`'s rest frame), and its subtree with it.
  struct Attachment {
    int joint = 0, to = 0;
    glm::vec3 offset{0.0f};
  };
  std::vector<Attachment> attachments;

  // Root motion and foot contact, resolved from RootMotionSettings by apply_settings().
  struct RootRules {
    bool foot_contact = false;  // the setting, and not one rig in two files, and feet on both sides
    bool follow_plants = true;
    bool in_place = false;
    float horizontal_scale = 1.0f, vertical_scale = 1.0f;
  };
  RootRules root_rules;

  std::vector<std::string> notes;

  // Tables for the CPU evaluation, derived by compile_plan from the fields above (a plan whose
  // parents, drivers, chords, feet, IK chains or controls are edited afterwards must refill them).
  // Per target joint: its subtrees in preorder. A joint k > j is below j exactly when
  // target_preorder[j] < target_preorder[k] <= target_preorder_end[j], and every such k is at most
  // target_subtree_last[j] (the largest index in j's subtree). When target_depth_first (every
  // subtree is contiguous, as the readers store them), j's descendants are [j + 1, last].
  std::vector<int> target_preorder, target_preorder_end, target_subtree_last;
  bool target_depth_first = false;
  std::vector<glm::mat4> target_rest_matrix;        // target_rest_local[j].matrix()
  std::vector<int> source_fk_joints;                // source joints a frame reads, ancestors included, ascending
  std::vector<int> source_drivers;                  // distinct driver joints, ascending
  std::vector<std::uint8_t> target_rotation_used;  // 1: a driven child reads this joint's world rotation
  // 1: a frame may read the joint's world transform (a driven child's parent, a foot, an IK chain
  // node, a control or its limb, the pelvis, or an ancestor of one); the others' are not computed.
  std::vector<std::uint8_t> target_world_used;
  // 1: the world transform may be read after imitation (the pelvis, a foot, an IK chain node, a
  // control joint or its limb, or an ancestor of one). The refreshes after foot contact, control
  // joints and IK update only these: a hand's fingers are not recomputed after each arm joint.
  std::vector<std::uint8_t> target_world_late;
};

// Compiles the plan, with `settings` applied (apply_settings) and validated (validate). Errors: a
// mapping that does not fit the rigs.
Result<RetargetPlan> compile_plan(const Rig& source, const Rig& target, const ChainMapping& mapping,
                                  const RetargetSettings& settings, const Clip* source_clip = nullptr);

// Resolves the per-frame settings into the plan (each IK chain's solve flag, solver, iterations,
// tolerance, d and anchor; the root rules), without recompiling: a real-time host calls it when a
// user changes d, IK on/off, the solver or root motion. Settings that shape the plan itself (rest
// alignment, floor mode, fps) take a new compile_plan.
void apply_settings(RetargetPlan& plan, const RetargetSettings& settings);

// Checks every table of the plan against its counts and ranges (what the CPU evaluation and the GPU
// kernel index without checking). compile_plan's plans pass; a plan edited afterwards is checked
// here before use (retarget_clip and the GPU backend do it themselves). Error code kInvalidPlan.
Status validate(const RetargetPlan& plan);

// Scratch memory for one thread: allocate once, reuse for every frame.
struct FrameScratch {
  std::vector<glm::mat4> source_world, target_world;
  std::vector<glm::vec3> points;
  std::vector<float> lengths;
  std::vector<glm::quat> world_rotation;
  void reserve(const RetargetPlan& plan);
};

// One frame: source local pose (+ its ancestor world) -> target local pose, with the settings the
// plan holds (apply_settings). No allocation once `scratch` is reserved for this plan. Checks the
// span sizes and the scratch (error kInvalidArgument); the plan itself is trusted (validate()).
Status retarget_frame(const RetargetPlan& plan, std::span<const Transform> source_local, const glm::mat4& source_ancestor,
                      std::span<Transform> target_local, FrameScratch& scratch);

// Every frame of a dense source clip, on `threads` threads (0 = all cores). Returns the target's
// dense clip at the same times. With `contacts` (the source's, detect_contacts on this clip), every
// chain with `plant` holds its goal where the foot landed during each contact of its source end.
// Errors: an invalid plan, a clip whose joints or arrays do not fit.
Result<DenseClip> retarget_clip(const RetargetPlan& plan, const DenseClip& source, int threads = 0,
                                const std::vector<FootContact>* contacts = nullptr);

// Whether `contacts` make a difference to this plan: a chain plants and one of its source ends has
// a contact.
bool plants(const RetargetPlan& plan, const std::vector<FootContact>& contacts);

// The planting table retarget_clip uses with `contacts` (the GPU backend uploads it): one row of
// plant_row(plan) entries per frame f. For IK chain c (plan.ik_chains order), entry
// [f * plant_row(plan) + c] is (landing point, w): the point in the target's world where the chain's
// end stays during a contact of its source end, and the weight in [0, 1] by which its goal moves
// there horizontally (1 from the contact's first frame to its last, rising over the chain's
// blend_frames before it and falling over those after; 0: not planted this frame; chains without
// `plant` are 0 throughout). The
// row's last entry, [f * plant_row(plan) + ik_chains.size()], is (shift, 0): the horizontal move of
// the pelvis, in the target's world, before IK (root_rules.follow_plants; 0 without it). Contacts
// outside the clip's frames, those whose source foot slides further than 0.1 of the source's
// height, and those whose source foot leaves its own leg (the joint whose chord leads to it) by more
// than 0.1 of their rest distance on a frame of the contact (an IK foot authored out of reach), are
// left out. `source` must fit the plan (the checks of retarget_clip).
inline size_t plant_row(const RetargetPlan& plan) { return plan.ik_chains.size() + 1; }
std::vector<glm::vec4> plant_targets(const RetargetPlan& plan, const DenseClip& source, const std::vector<FootContact>& contacts);

// The source floor for a clip under FloorMode::kClip: the 5th percentile of its lowest joint.
float clip_floor(const Skeleton& source, const Clip& clip, const glm::vec3& up);

}  // namespace chainshift
