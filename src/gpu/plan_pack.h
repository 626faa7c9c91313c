// The RetargetPlan packed for the GPU kernel (layout: shaders/plan_layout.h, shared with the
// shader), and read back from the packed tables for the layout test.
#pragma once

#include <vector>

#include <glm/glm.hpp>

#include "chainshift/retarget.h"

namespace chainshift::gpu {

// Every plan's tables, concatenated (bindings 0 and 1 of retarget.comp).
struct PlanTables {
  std::vector<glm::vec4> f;
  std::vector<glm::ivec4> i;
};

// Appends `plan`'s tables as they are (the plan must pass validate()), of the IK chains those that
// solve; returns the index of its header in tables.i.
int pack_plan(const RetargetPlan& plan, PlanTables& tables);

// The plan fields the tables at `header` hold, read back through the same layout: every field
// pack_plan writes is set (ik_chains: the chains that solve), the others keep their defaults.
RetargetPlan unpack_plan(const PlanTables& tables, int header);

int anchor_code(Anchor anchor);  // CS_ANCHOR_*
int solver_code(Solver solver);  // CS_SOLVER_*

}  // namespace chainshift::gpu
