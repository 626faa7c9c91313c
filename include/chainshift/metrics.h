// Quality metrics for retargeted motion, in the units the tests and the pairing study use.
#pragma once

#include <string>
#include <vector>

#include "chainshift/error.h"
#include "chainshift/matching.h"

namespace chainshift {

// A labelled limb segment: the direction from joint `from` to joint `to`.
struct SegmentLabel {
  std::string name;  // shared between characters: "upper_arm.L", "shin.R", "spine", ...
  std::string from, to;
};

struct SegmentError {
  std::string name;
  float mean_deg = 0.0f, p95_deg = 0.0f, max_deg = 0.0f;
};

struct DirectionReport {
  std::vector<SegmentError> segments;  // per label name present on both sides
  float mean_deg = 0.0f, p95_deg = 0.0f;  // over all segments and frames
};

// The angle between the source's and the target's segment directions, each in its own canonical
// frame, over every frame. `source_world` / `target_world` are per-frame world transforms
// (frame * joints + joint). Errors: labels whose joints are missing, world arrays shorter than
// `frames` frames.
Result<DirectionReport> limb_direction_errors(const Rig& source, const std::vector<glm::mat4>& source_world,
                                      const std::vector<SegmentLabel>& source_labels, const Rig& target,
                                      const std::vector<glm::mat4>& target_world,
                                      const std::vector<SegmentLabel>& target_labels, int frames);

}  // namespace chainshift
