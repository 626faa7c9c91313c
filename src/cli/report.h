// `chainshift bake --report DIR`: the quality figures of each job, measured from what it baked, its
// thumbnails (a small contact sheet from the preview renderer) and the page that shows them,
// DIR/index.html: one row per job, plain HTML and inline SVG, no script, opens offline from the
// folder. Every name on the page is HTML-escaped; every file is written atomically, inside DIR,
// under a name made of letters, digits and -._ only.
//
// Units: lengths in heights of the character they belong to (source figures in source heights,
// target figures in target heights); bone-length drift as a fraction of the bone's rest length.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "chainshift/character.h"
#include "chainshift/device.h"
#include "chainshift/matching.h"
#include "common.h"

namespace chainshift::cli {

// A matched confidence under this (and above 0) is flagged as low on the page.
inline constexpr float kLowConfidence = 0.05f;

struct MappingRow {
  std::string target_chain, source_chain;  // source_chain empty: unmatched
  float score = 0.0f, confidence = 0.0f;
};

// One source foot joint with contacts, and the target chain end that follows it.
struct FootFigures {
  std::string foot;          // the source joint
  std::string target_joint;  // the end of the target chain whose source end is this joint; empty: none (a toe)
  int contacts = 0, contact_frames = 0;
  float source_slide = 0.0f;   // largest over its contacts (FootContact::slide), source heights
  float target_slide = -1.0f;  // the target end's horizontal travel over the same frames, largest; < 0: no target end
  // The largest horizontal distance of the target end from its planting goal (plant_targets) on the
  // frames where it is fully planted; < 0: not planted.
  float goal_distance = -1.0f;
};

struct ClipFigures {
  std::string name;  // in the output
  int frames = 0;
  float duration = 0.0f;  // seconds
  // |bone length / rest length - 1| over the target's bones (those at least 1 % of its height
  // long, the pelvis's link to its parent and those above it left out: root motion moves them),
  // against its rest (bind) pose: the largest over bones and frames, the joint at the bone's end,
  // and the mean over frames of each frame's largest.
  float drift_max = 0.0f, drift_mean = 0.0f;
  std::string drift_bone;
  std::vector<FootFigures> feet;
  // The chart: per target leg end, its height above the target's floor each frame (target
  // heights), and the frames its source foot is in contact.
  struct Line {
    std::string name;
    std::vector<float> height;
    std::vector<std::pair<int, int>> contacts;  // first, last (inclusive)
  };
  std::vector<Line> lines;
};

// The figures of one baked clip: `work` as the job ran it, `result` the target's frames.
ClipFigures measure_clip(const Skeleton& target_skeleton, const Rig& target, const ClipWork& work, const DenseClip& result,
                         const std::string& name);

// The mapping as the page lists it, and its warnings: low-confidence or contested matches,
// unmatched target chains, source chains that drive nothing.
std::vector<MappingRow> mapping_rows(const Rig& source, const Rig& target, const ChainMapping& mapping);
std::vector<std::string> mapping_warnings(const Rig& source, const Rig& target, const ChainMapping& mapping);

struct JobReport {
  int index = 0;
  std::string source, target;
  bool ok = false, ran = false;
  std::string error;
  double ms = 0.0;
  std::vector<std::string> outputs;
  std::vector<MappingRow> mapping;
  std::vector<std::string> warnings;
  std::vector<ClipFigures> clips;
  std::string thumbnail;  // file name in DIR; empty: none
  int thumbnail_width = 0, thumbnail_height = 0;
  std::string thumbnail_caption;
};

struct ReportSummary {
  int succeeded = 0, failed = 0, not_run = 0, total_jobs = 0;
  std::string interrupted;  // empty, "SIGINT" or "SIGTERM"
  std::string shard;        // empty: the whole bake, else "I/N"
  std::string device, format;
  double ms = 0.0;
};

// The page, from the jobs in order.
std::string report_html(const std::vector<JobReport>& jobs, const ReportSummary& summary);

// What a thumbnail is drawn from; every pointer valid during thumbnail().
struct ThumbnailInput {
  int job = 0;
  std::string source_file, target_file;
  const Character* source = nullptr;
  const Character* target = nullptr;
  const Rig* source_rig = nullptr;
  const Rig* target_rig = nullptr;
  const ClipWork* work = nullptr;
  const DenseClip* result = nullptr;  // the job's frames of that clip
};

class ReportWriter {
 public:
  // Makes DIR when missing and checks that index.html is not an input of the run; with the preview
  // renderer, opens the Vulkan device the thumbnails are drawn on. Throws Error: DIR is a file or
  // cannot be made, index.html is an input, no renderer in this build, no Vulkan device.
  ReportWriter(const std::string& dir, const RunInputs& inputs);
  ~ReportWriter();
  ReportWriter(const ReportWriter&) = delete;
  ReportWriter& operator=(const ReportWriter&) = delete;

  // Renders and writes the job's thumbnail sheet (4 frames, three-quarter view, source | target)
  // and records it in *report. Thread-safe: one render at a time. Throws Error.
  void thumbnail(const ThumbnailInput& input, JobReport* report);
  // Writes DIR/index.html (atomically) and returns its path.
  std::string write(const std::vector<JobReport>& jobs, const ReportSummary& summary) const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace chainshift::cli
