// Reading and writing characters and clips: glTF 2.0 (.gltf, .glb) and BVH.
//
// Every reader rejects bad input (truncated files, wrong counts, out-of-range indices, NaN/Inf,
// cycles, missing buffers, duplicate joint names) with an Error whose message starts with the file
// name and names the element and the problem. Writers write to a temporary file in the output's
// folder and rename it into place, so a failure never leaves a partial output file.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <variant>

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
  uint64_t max_file_bytes = uint64_t{1} << 30;      // the file itself (.gltf, .glb, .bvh, JSON): 1 GiB
  uint64_t max_buffer_bytes = uint64_t{1} << 30;    // one buffer or image: a file, a BIN chunk, a declared byteLength
  uint64_t max_data_uri_bytes = uint64_t{256} << 20;  // one data: URI's text (base64), before decoding, and any JSON string: 256 MiB
  size_t max_joints = 65536;         // BVH joints + End Sites; glTF nodes
  size_t max_depth = 1000;           // joint / node hierarchy depth (the root is depth 0)
  size_t max_frames = 2'000'000;     // frames of a BVH clip, keys of one glTF sampler (4.6 h at 120 fps)
  size_t max_channels = 100'000;     // channels of one clip (BVH: CHANNELS entries; glTF: animation channels)
  double max_duration_s = 86'400.0;  // one clip's length in seconds (a day)
  size_t max_total_keys = 50'000'000;  // glTF: keys over every channel of every animation (accessors may share bytes)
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

// By extension: .gltf / .glb -> read_gltf, .bvh -> read_bvh.
Result<Character> load_character(const std::string& path, const LoadOptions& options = default_load_options());
std::string file_name_component(const std::string& name);

// glTF 2.0. Picks the skin whose joints drive the most animation channels (ties: the most joints,
// then the first) and says which in Character::notes. Inverse bind matrices are read in world space
// or in the skinned mesh node's space, whichever puts the bind pose where the node hierarchy does.
// Every animation becomes a Clip (channels on joint and ancestor nodes; other channels and morph
// weights stay in the asset for export).
Result<Character> read_gltf(const std::string& path, const LoadOptions& options = default_load_options());

// BVH: ROOT / JOINT / End Site, OFFSET, CHANNELS (3 or 6, any order), MOTION. End Sites become leaf
// joints flagged end_site. Position channels replace the OFFSET; rotations compose in the listed
// order, in degrees. One clip, named after the file stem, frame k at k x frame time. A Frames count
// that disagrees with the rows present is a note (the rows present are used), not an error.
Result<Character> read_bvh(const std::string& path, const LoadOptions& options = default_load_options());

// Writes `target` back with every original element of its asset (meshes, materials, images,
// skins, other animations) plus `new_clips` as new animations (LINEAR samplers, times in seconds).
// Output kind by extension: .glb (one binary file) or .gltf (JSON + a .bin named after it, images
// copied beside it). A target read from BVH is written as a skeleton-only glTF.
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

// ---- Retarget settings file (JSON) ----

// {"defaults": {"ik": "auto"|"on"|"off", "solver": "fabrik"|"ccd"|"jacobian", "iterations": int > 0,
//               "tolerance": number > 0, "d": number, "anchor": "auto"|"relative"|"world"|"floor"},
//  "chains": {"<target chain>": {the same keys, any subset}},
//  "root_motion": {"floor": "auto"|"world"|"clip", "horizontal_scale": number >= 0,
//                  "vertical_scale": number >= 0, "in_place": bool},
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

}  // namespace chainshift::io
