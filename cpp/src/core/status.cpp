#include "dualasm/core/status.h"

#include <string>

#include "dualasm/core/errors.h"

namespace dualasm {

namespace {
constexpr const char* kStatusNames[] = {"success",   "infeasible",    "timeout",
                                        "cancelled", "invalid_start", "invalid_goal"};
}  // namespace

const char* to_string(Status status) { return kStatusNames[static_cast<int>(status)]; }

Status status_from_string(const std::string& name) {
  for (int i = 0; i < 6; ++i)
    if (name == kStatusNames[i]) return static_cast<Status>(i);
  throw InputError("unknown status '" + name +
                   "'; expected success, infeasible, timeout, cancelled, invalid_start or "
                   "invalid_goal");
}

}  // namespace dualasm
