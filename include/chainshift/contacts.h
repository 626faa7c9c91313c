// Foot contacts of a source clip (issue 12, item 1): when each foot joint is on the ground, found
// from its height and horizontal speed with hysteresis and a minimum duration. Every foot of a
// biped or a creature alike (the plan's source ankles and the joints below them, toes included).
//
// Units: heights are fractions of the character's height above the joint's own ground level in the
// clip (its 2nd percentile height: a toe, an ankle at 5 % or a chibi ankle at 12 % each have their
// own), speeds are character heights per second, relative to the lowest foot's (so an in-place
// clip, whose stance foot slides back under a still root, has its steps too). A joint enters contact when it is below `height`
// and slower than `speed`, and leaves when it rises above `release_height` or moves faster than
// `release_speed`; contacts shorter than `min_duration` seconds are dropped.
#pragma once

#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "chainshift/clip.h"
#include "chainshift/error.h"
#include "chainshift/skeleton.h"

namespace chainshift {

struct ContactSettings {
  float height = 0.03f;
  float release_height = 0.05f;
  float speed = 0.15f;
  float release_speed = 0.3f;
  float min_duration = 0.1f;
};

// One contact: source joint `joint` is on the ground from frame `first` to frame `last` (inclusive).
// `slide`: how far the joint moves along the floor from its first to its last frame, in character
// heights (near 0 for a foot on the floor; a stride for an in-place clip's stance foot, which slides
// back under a still root).
struct FootContact {
  int joint = -1;
  std::string name;
  int first = 0, last = 0;
  float slide = 0.0f;
};

// A contact given by hand (the settings file's "contacts"), in place of detection: the source
// joint's name and its first and last frame (the frames `retarget --json` lists contacts in).
struct GivenContact {
  std::string foot;
  int first = 0, last = 0;
};

// The given contacts of one clip as FootContacts (with their slide, measured as detect_contacts
// does), ordered by joint then first frame. Errors name the foot or the frames that do not fit the
// skeleton or the clip.
Result<std::vector<FootContact>> given_contacts(const Skeleton& skeleton, const DenseClip& clip,
                                                const std::vector<GivenContact>& given, const glm::vec3& up, float height);

// The contacts of `feet` (source joint indices) over every frame of `clip` (frames of `skeleton`),
// ordered by joint then by first frame. `up` is the character's up direction, `height` its height
// (file units). A clip of one frame, or whose times do not increase, has no speed: no contacts.
std::vector<FootContact> detect_contacts(const Skeleton& skeleton, const DenseClip& clip, const std::vector<int>& feet,
                                         const glm::vec3& up, float height, const ContactSettings& settings = {});

}  // namespace chainshift
