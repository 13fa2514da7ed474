#pragma once
// A piecewise-linear path in the 12-D joint space and the checks every planner output passes.
#include <vector>

#include "dualasm/core/types.h"
#include "dualasm/planning/state_validator.h"

namespace dualasm {

/// Waypoints q12 (rad); the motion between consecutive waypoints is linear in joint space.
using JointPath = std::vector<Vector12>;

/// Sum of the 12-D Euclidean lengths of the segments (rad).
double path_length(const JointPath& path);

/// The collision-check resolution (rad, largest joint step between checked states) accepted by
/// the planners and path checks. Finer than 1e-5 rad a single 2π motion would take over 600,000
/// validity checks (1e-9 rad: 6·10⁹, hours, and more steps than an int counts).
inline constexpr double kMinResolution = 1e-5;
inline constexpr double kMaxResolution = 1.0;

/// Throws InputError naming `field` and the value unless kMinResolution ≤ resolution ≤
/// kMaxResolution.
void check_resolution(double resolution, const char* field = "resolution");

/// Number of equal steps from a to b such that no joint moves more than `resolution` (rad) in
/// one step; at least 1, at most INT_MAX.
int segment_steps(const Vector12& a, const Vector12& b, double resolution);

/// Outcome of a dense sweep along a path.
struct PathCheck {
  bool valid = true;
  int segment = -1;               ///< first segment holding an invalid state (-1 when valid)
  double fraction = 0.0;          ///< where in that segment, 0..1
  Vector12 q = Vector12::Zero();  ///< the first invalid state found
  long checks = 0;                ///< states checked
};

/// Checks every waypoint and, on each segment, the states at segment_steps(a, b, resolution)
/// equal steps, in order. Independent of OMPL: the planner re-checks its output with this.
PathCheck check_path(const StateValidator& validator, const JointPath& path, double resolution);

/// The same path with intermediate states inserted so that no joint moves more than
/// `resolution` (rad) between consecutive waypoints.
JointPath densify(const JointPath& path, double resolution);

}  // namespace dualasm
