// The retargeter called the way most tests want it: settings applied to a copy of the plan
// (apply_settings) and errors thrown (a test fails on the exception with its message).
#pragma once

#include "chainshift/retarget.h"

namespace chainshift::testing {

inline RetargetPlan with_settings(const RetargetPlan& plan, const RetargetSettings& settings) {
  RetargetPlan p = plan;
  apply_settings(p, settings);
  return p;
}

inline DenseClip retarget_with(const RetargetPlan& plan, const RetargetSettings& settings, const DenseClip& source, int threads = 0) {
  return retarget_clip(with_settings(plan, settings), source, threads).take();
}

}  // namespace chainshift::testing
