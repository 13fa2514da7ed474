#include "dualasm/planning/joint_path.h"

#include <algorithm>
#include <climits>
#include <cmath>
#include <sstream>

#include "dualasm/core/errors.h"

namespace dualasm {

double path_length(const JointPath& path) {
  double length = 0.0;
  for (std::size_t i = 1; i < path.size(); ++i) length += (path[i] - path[i - 1]).norm();
  return length;
}

void check_resolution(double resolution, const char* field) {
  if (!(resolution >= kMinResolution && resolution <= kMaxResolution)) {
    std::ostringstream msg;
    msg << field << " must be in [" << kMinResolution << ", " << kMaxResolution
        << "] rad (the largest joint step between checked states), got " << resolution;
    throw InputError(msg.str());
  }
}

int segment_steps(const Vector12& a, const Vector12& b, double resolution) {
  const double steps = std::ceil((b - a).cwiseAbs().maxCoeff() / resolution - 1e-12);
  if (!(steps >= 1)) return 1;  // also NaN
  return steps >= static_cast<double>(INT_MAX) ? INT_MAX : static_cast<int>(steps);
}

PathCheck check_path(const StateValidator& validator, const JointPath& path, double resolution) {
  PathCheck out;
  const auto fail = [&](int segment, double fraction, const Vector12& q) {
    out.valid = false;
    out.segment = segment;
    out.fraction = fraction;
    out.q = q;
    return out;
  };
  if (path.empty()) return out;
  ++out.checks;
  if (!validator.is_valid(path[0])) return fail(0, 0.0, path[0]);
  for (std::size_t s = 0; s + 1 < path.size(); ++s) {
    const Vector12& a = path[s];
    const Vector12& b = path[s + 1];
    const int n = segment_steps(a, b, resolution);
    for (int i = 1; i <= n; ++i) {
      const double t = static_cast<double>(i) / n;
      const Vector12 q = i == n ? b : Vector12(a + t * (b - a));
      ++out.checks;
      if (!validator.is_valid(q)) return fail(static_cast<int>(s), t, q);
    }
  }
  return out;
}

JointPath densify(const JointPath& path, double resolution) {
  JointPath out;
  if (path.empty()) return out;
  out.push_back(path[0]);
  for (std::size_t s = 0; s + 1 < path.size(); ++s) {
    const Vector12& a = path[s];
    const Vector12& b = path[s + 1];
    const int n = segment_steps(a, b, resolution);
    for (int i = 1; i < n; ++i) out.push_back(a + (static_cast<double>(i) / n) * (b - a));
    out.push_back(b);
  }
  return out;
}

}  // namespace dualasm
