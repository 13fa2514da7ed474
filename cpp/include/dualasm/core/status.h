#pragma once
// The one outcome type of every long call: a motion query, a straight line, the assembly search
// and a whole plan (cf. OMPL's PlannerStatus). plan.json stores to_string().
#include <string>

namespace dualasm {

enum class Status {
  Success,       ///< a solution: a valid path, a solved search, a verified plan
  Infeasible,    ///< no solution as posed; everything promised was examined
  Timeout,       ///< the termination condition's time budget ran out
  Cancelled,     ///< the termination condition's stop flag fired (Ctrl-C, cancel())
  InvalidStart,  ///< a motion's start is outside the limits or in collision
  InvalidGoal,   ///< a motion's goal is outside the limits or in collision
};

/// "success", "infeasible", "timeout", "cancelled", "invalid_start", "invalid_goal".
const char* to_string(Status status);
/// The inverse of to_string; anything else throws InputError listing the names.
Status status_from_string(const std::string& name);

}  // namespace dualasm
