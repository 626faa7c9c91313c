// Reading and writing characters and clips: glTF 2.0 (.gltf, .glb), BVH and FBX (read only).
//
// Every reader rejects bad input (truncated files, wrong counts, out-of-range indices, NaN/Inf,
// cycles, missing buffers, duplicate joint names) with an Error whose message starts with the file
// name and names the element and the problem. Writers write to a temporary file in the output's
// folder and rename it into place, so a failure never leaves a partial output file.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <variant>

#include <glm/glm.hpp>

#include "chainshift/character.h"
#include "chainshift/error.h"
#include "chainshift/matching.h"
#include "chainshift/retarget.h"

namespace chainshift::io {

using Status = Result<std::monostate>;
inline Status ok_status() { return Status(std::monostate{}); }

// ---- Hostile input: confinement and limits ----

// What a reader accepts. Every limit is checked before the work it bounds (a .glb's header and chunk
// headers before its body, a file's size before reading it, a data URI's base64 length before
// decoding it, a declared count before allocating for it); exceeding one is an Error naming the
// file and the limit ("LoadLimits::max_joints"). The defaults are far above any real asset.
struct LoadLimits {
  uint64_t max_file_bytes = uint64_t{1} << 30;      // the file itself (.gltf, .glb, .bvh, .fbx, JSON) or the bytes given: 1 GiB
  uint64_t max_buffer_bytes = uint64_t{1} << 30;    // one buffer or image: a file, a BIN chunk, a declared byteLength
  uint64_t max_data_uri_bytes = uint64_t{256} << 20;  // one data: URI's text (base64), before decoding, and any JSON string: 256 MiB
  size_t max_joints = 65536;         // BVH joints + End Sites; glTF nodes; FBX nodes (after assimp's parse)
  size_t max_depth = 1000;           // joint / node hierarchy depth (the root is depth 0)
  size_t max_frames = 2'000'000;     // frames of a BVH clip, keys of one glTF sampler or FBX curve (4.6 h at 120 fps)
  size_t max_channels = 100'000;     // channels of one clip (BVH: CHANNELS entries; glTF: animation channels; FBX: animated nodes of a take)
  double max_duration_s = 86'400.0;  // one clip's length in seconds (a day)
  size_t max_total_keys = 50'000'000;  // glTF, FBX: keys over every channel of every animation (accessors may share bytes)
};

struct LoadOptions {
  // Off (the default): a glTF's external buffer and image URIs must resolve, after percent-decoding,
  // `..` and symlinks, to a file inside the model's folder (compared by path components), and a URI
  // that is absolute, escapes the folder or has a scheme other than data: is an Error naming the
  // file and the URI. On: paths outside the folder are read too (other schemes stay an error).
  bool allow_outside_uris = false;
  LoadLimits limits;
};

// "joints=200000,depth=5000,file_bytes=4G": each KEY, a LoadLimits field without "max_" (file_bytes,
// buffer_bytes, data_uri_bytes, joints, depth, frames, channels, duration_s, total_keys), sets that
// limit of `limits` to VALUE, a whole number above 0 (the byte limits may end in K, M or G, powers of
// 1024; duration_s: seconds, any number above 0); the other limits keep their values. An unknown key
// or a bad value is an Error naming it ("--limits: ..."). format_load_limits writes the same form.
Result<LoadLimits> parse_load_limits(const std::string& text, LoadLimits limits = {});
std::string format_load_limits(const LoadLimits& limits);

// The options the readers use when none are given (the JSON readers too, for max_file_bytes). The
// command line sets them from --allow-outside-uris and --limits before reading anything; change them
// only while no reader runs.
LoadOptions& default_load_options();

// By extension (any case): .gltf / .glb -> read_gltf, .bvh -> read_bvh, .fbx -> read_fbx.
Result<Character> load_character(const std::string& path, const LoadOptions& options = default_load_options());

// ---- Loading from memory ----

enum class FileKind { kGltf, kGlb, kBvh, kFbx };

// The kind a file name's extension stands for (.gltf, .glb, .bvh, .fbx, any case); empty otherwise.
std::optional<FileKind> file_kind_from_name(const std::string& name);

// Gives the bytes of a .gltf's external buffer or image: called with the URI as the document writes
// it, percent-decoded ("textures/skin.png"), once per URI. An Error (or an exception) fails the
// read with "<name>: ... '<uri>' cannot be resolved: <its message>".
using UriResolver = std::function<Result<std::string>(const std::string& uri)>;

// Reads a character from bytes in memory, with the same checks, limits and messages as the path
// version (LoadLimits::max_file_bytes bounds bytes.size()); `name` stands for the file in messages
// and in Character::path, and no file is opened. kGltf: external URIs go to `resolver`; without
// one, a URI other than data: is an Error naming it (absolute URIs and schemes stay errors either
// way). kGlb: a binary glTF (its BIN chunk, data: URIs and, through `resolver`, external ones).
// A Character read from memory writes back like one read from a file (write_gltf).
Result<Character> load_character(std::string_view bytes, FileKind kind, const std::string& name,
                                 const LoadOptions& options = default_load_options(), const UriResolver& resolver = {});

// ---- A skeleton from a host engine's arrays ----

// One joint per entry; the spans are indexed alike. `parents[j]` is the index of j's parent in
// these arrays, -1 for the one root; any order (a parent after its child is reordered, see
// SkeletonFromArrays::joint_of_input). The rest pose is either `rest_local` (T, R, S per joint) or
// `rest_local_matrices` (affine, no shear), in the parent's space; the root's in the space of
// `ancestor_world`. Optional: `inverse_bind` (world-space inverse bind matrices, when the bind pose
// differs from the rest pose; the rest pose is then derived from them, as the file readers do, and
// the given one kept as the node pose) and `deforms` (1 for joints that carry vertices; empty: all).
// Units are the host's (the engine measures in heights of the character, metres when asked).
struct SkeletonArrays {
  std::span<const std::string> names;
  std::span<const int> parents;
  std::span<const Transform> rest_local;
  std::span<const glm::mat4> rest_local_matrices;
  std::span<const glm::mat4> inverse_bind;
  std::span<const std::uint8_t> deforms;
  glm::mat4 ancestor_world{1.0f};
  // Off: a parent listed after its child is an Error instead of a reordering.
  bool allow_reorder = true;
};

struct SkeletonFromArrays {
  Skeleton skeleton;
  // The skeleton's joint for each input index (identity when the input was parent-before-child),
  // so a host can scatter chainshift's poses back into its own order.
  std::vector<int> joint_of_input;
};

// Validates and builds. Errors (Result, never an exception), naming the joint by index and name:
// mismatched span sizes, no rest pose or both, an empty or duplicate name, a parent index out of
// range or equal to the joint, a parent cycle, no root or several roots, a parent after its child
// with allow_reorder off, non-finite values, a zero quaternion, a matrix that is not affine or is
// singular. `what` names the source in messages ("host skeleton").
Result<SkeletonFromArrays> skeleton_from_arrays(const SkeletonArrays& arrays, const std::string& what = "host skeleton");
std::string file_name_component(const std::string& name);

// glTF 2.0. Picks the skin whose joints drive the most animation channels (ties: the most joints,
// then the first) and says which in Character::notes. Inverse bind matrices are read in world space
// or in the skinned mesh node's space, whichever puts the bind pose where the node hierarchy does.
// Every animation becomes a Clip (channels on joint and ancestor nodes; other channels and morph
// weights stay in the asset for export).
Result<Character> read_gltf(const std::string& path, const LoadOptions& options = default_load_options());

// FBX 7.x, binary or ASCII, through assimp (pivots, pre/post-rotations and offsets folded into the
// nodes as assimp exposes them). The skeleton is the skinned bones (every mesh's clusters; in a
// file without skin, the animated nodes) plus the nodes between them and their common ancestor,
// plus the mesh-less nodes below them (end bones: leaves without a cluster named "...end" are
// flagged end_site); nodes above are Skeleton::ancestors. Rest means bind: a bone's bind pose is its
// cluster's TransformLink (assimp's offset matrix, read in the mesh node's space); node_local is the
// node pose. Units and axes from GlobalSettings (UnitScaleFactor, Up/Front/CoordAxis and signs) are
// converted by a change of basis to metres, +Y up, +Z front, so every transform, key and position
// comes out in the engine's convention. Every take (AnimStack) with a key on the skeleton becomes a
// Clip named as in the file ("mixamo.com", "Armature|Walk"), LINEAR, times in seconds. Names are
// kept as written ("mixamorig:Hips"). The meshes are kept in the bind pose's world space (read_meshes):
// skinned by their clusters (the four largest weights), a mesh without clusters rigid with the
// joint above it; polygons split into fans; materials give their diffuse colour and opacity
// (textures are not read).
Result<Character> read_fbx(const std::string& path, const LoadOptions& options = default_load_options());

// BVH: ROOT / JOINT / End Site, OFFSET, CHANNELS (3 or 6, any order), MOTION. End Sites become leaf
// joints flagged end_site. Position channels replace the OFFSET; rotations compose in the listed
// order, in degrees. One clip, named after the file stem, frame k at k x frame time. A Frames count
// that disagrees with the rows present is a note (the rows present are used), not an error.
Result<Character> read_bvh(const std::string& path, const LoadOptions& options = default_load_options());

// Writes `target` back with every original element of its asset (meshes, materials, images,
// skins, other animations) plus `new_clips` as new animations (LINEAR samplers, times in seconds).
// Output kind by extension: .glb (one binary file) or .gltf (JSON + a .bin named after it, images
// copied beside it). A target read from BVH is written as a skeleton-only glTF (one node per joint
// under its ancestor nodes, with the new animations; no mesh); one read from FBX the same with its
// meshes (read_meshes) skinned to those joints: one skin (inverse bind = Skeleton::offset), one mesh
// node per primitive at the scene's root, one material (base colour) per primitive.
Status write_gltf(const Character& target, std::span<const Clip> new_clips, const std::string& out_path);

struct BvhWriteOptions {
  std::string rotation_order = "ZYX";  // any permutation of X, Y, Z: channels listed in this order
  enum class Positions { kRoot, kAll, kAnimated } positions = Positions::kAnimated;
  float frame_time = 0.0f;  // seconds; 0 = from the spacing of dense.times (1/30 s for one frame)
};

// Writes `skeleton` (OFFSETs from its rest pose; End Site joints as End Sites, other leaves get an
// End Site continuing their incoming bone) and the frames of `dense` (local poses of `skeleton`).
// Scale is not representable in BVH and is dropped. The BVH root absorbs the ancestor nodes.
Status write_bvh(const Skeleton& skeleton, const DenseClip& dense, const std::string& out_path,
                 const BvhWriteOptions& options = {});

// Writes `bytes` to `path` through a temporary file in the same folder and a rename.
Status write_file_atomically(const std::string& path, std::string_view bytes);

// ---- Armature and mapping files (JSON) ----

// {"chains":[{"name","root","end"}], "controls":[names], "attach":{"control":"limb joint"},
//  "rename":{"old":"new"}}. Unknown keys are an error.
Result<ArmatureEdits> read_armature_file(const std::string& path);

// The mapping document: {"source", "target", "pairs":[{"target_chain","source_chain"|null,"score",
// "confidence"}], "chains":{"source":[{"name","joints":[names, chain root first],"virtual_end"?}],
// "target":[...]}}.
std::string mapping_to_json(const std::string& source_file, const Rig& source, const std::string& target_file,
                            const Rig& target, const ChainMapping& mapping);
Status write_mapping(const std::string& path, const std::string& source_file, const Rig& source,
                     const std::string& target_file, const Rig& target, const ChainMapping& mapping);
// Reads a (possibly hand-edited) mapping and uses it as is: the rigs' chains are replaced by the
// file's chain lists and the pairs by the file's pairs. Unknown chain or joint names are an Error.
Result<ChainMapping> read_mapping(const std::string& path, Rig& source, Rig& target);

// ---- Meshes, for drawing (src/render) ----

// One triangle list of a character's meshes, in the bind pose's world space: a vertex skinned by
// joint j at weight w moves by w * (world_j(pose) * Skeleton::offset[j]), so the rest pose puts it
// where the file does. Joints are skeleton joint indices (a skin other than the skeleton's, or a
// rigid mesh below a joint node, is remapped; a joint outside the skeleton drops its weight and the
// rest are renormalised; a vertex left with none follows the root).
struct MeshPrimitive {
  std::string name;                 // "<mesh name>/<primitive index>"
  std::vector<glm::vec3> positions;
  std::vector<glm::vec3> normals;   // unit; flat normals when the file has none
  std::vector<glm::vec2> uvs;       // TEXCOORD_0, empty when absent
  std::vector<glm::uvec4> joints;
  std::vector<glm::vec4> weights;   // sum 1
  std::vector<std::uint32_t> indices;  // triangles (strips and fans are expanded; points and lines skipped)
  glm::vec4 base_color{1.0f};       // pbrMetallicRoughness.baseColorFactor (linear)
  int texture = -1;                 // base colour texture: index into CharacterMeshes::images, or -1
};

// An image as the file stores it (PNG or JPEG bytes, never decoded here).
struct EncodedImage {
  std::string mime_type;  // "image/png", "image/jpeg" or empty when the file does not say
  std::vector<unsigned char> bytes;
};

struct CharacterMeshes {
  std::vector<MeshPrimitive> primitives;
  std::vector<EncodedImage> images;
};

// The triangle meshes of a character read from glTF (the nodes of the default scene, or of every
// scene when there is none, that hang below or are skinned to the skeleton), or from FBX (kept by
// read_fbx). A BVH character has none here: an empty result, not an error. Errors: a malformed accessor, named as
// the reader names it.
Result<CharacterMeshes> read_meshes(const Character& character);

// ---- Retarget settings file (JSON) ----

// {"defaults": {"ik": "auto"|"on"|"off", "solver": "fabrik"|"ccd"|"jacobian", "iterations": int > 0,
//               "tolerance": number > 0, "d": number, "anchor": "auto"|"relative"|"world"|"floor"|"contact"},
//  "chains": {"<target chain>": {the same keys, any subset}},
//  "root_motion": {"floor": "auto"|"world"|"clip", "horizontal_scale": number >= 0,
//                  "vertical_scale": number >= 0, "in_place": bool, "foot_contact": bool},
//  "rest_alignment": "align"|"none", "fps": number >= 0}
// Every key is optional; what is missing keeps RetargetSettings' defaults. A chain's keys override
// "defaults", and its other keys take "defaults" (wherever "defaults" stands in the file), so
// RetargetSettings::chains holds fully resolved entries. Unknown keys, wrong types and values out of
// range are an Error naming the file and the key path ("s.json: chains.upperarm.l.solver: unknown
// solver 'foo'"). Chain names are not checked against any rig here: the caller does that once it
// has the target's chains (settings_chains_unknown_to).
Result<RetargetSettings> read_settings(const std::string& path);
// Parses a settings document given as text; `path` only names it in error messages.
Result<RetargetSettings> parse_settings(const std::string& path, const std::string& text);
// The chain names of `settings.chains` that `target` has no chain of, in name order.
std::vector<std::string> settings_chains_unknown_to(const RetargetSettings& settings, const Rig& target);
// The settings as a document read_settings reads back to the same values: every key written out
// (defaults, each chain fully resolved, root_motion, rest_alignment, fps, contacts), numbers in the
// shortest text that reads back to the same float. write_settings_file replaces `path` atomically.
std::string settings_to_json(const RetargetSettings& settings);
Status write_settings_file(const std::string& path, const RetargetSettings& settings);

}  // namespace chainshift::io
