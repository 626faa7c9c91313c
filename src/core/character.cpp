#include "chainshift/character.h"

namespace chainshift {

int Character::find_clip(const std::string& name) const {
  if (name.empty()) return clips.empty() ? -1 : 0;
  for (size_t i = 0; i < clips.size(); ++i)
    if (clips[i].name == name) return static_cast<int>(i);
  return -1;
}

}  // namespace chainshift
