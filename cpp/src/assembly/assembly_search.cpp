// The public face of the assembly search: options checked, one SearchCore run per call with
// the strategy of the chosen method (search_core.h; search_method1.cpp, search_method2.cpp,
// search_exhaustive.cpp), and the workspace bound.
#include "dualasm/assembly/assembly_search.h"

#include <limits>
#include <string>

#include "dualasm/core/errors.h"
#include "search_core.h"

namespace dualasm {

using search_detail::SearchCore;
using search_detail::SearchStrategy;

namespace {

std::unique_ptr<SearchStrategy> make_strategy(SearchMethod method) {
  switch (method) {
    case SearchMethod::Method1:
      return search_detail::make_method1();
    case SearchMethod::Method2:
      return search_detail::make_method2();
    default:
      return search_detail::make_exhaustive();
  }
}

}  // namespace

std::uint64_t assembly_ik_seed(std::uint64_t seed, int arm, int part, int grasp, int candidate,
                               int pose) {
  return search_detail::key_seed(seed, arm, part, grasp, candidate, pose);
}

SearchMethod search_method_from_string(const std::string& name) {
  if (name == "method1") return SearchMethod::Method1;
  if (name == "method2") return SearchMethod::Method2;
  if (name == "exhaustive" || name == "method3") return SearchMethod::Exhaustive;
  throw InputError("method must be \"method1\", \"method2\" or \"exhaustive\", got \"" + name +
                   "\"");
}

const char* to_string(SearchMethod m) {
  switch (m) {
    case SearchMethod::Method1:
      return "method1";
    case SearchMethod::Method2:
      return "method2";
    default:
      return "exhaustive";
  }
}

AssemblySearch::AssemblySearch(const RobotModel& model, const IkSolver& ik_right,
                               const IkSolver& ik_left, const AssemblyCollision& collision,
                               AssemblyProblem problem)
    : model_(&model),
      ik_{&ik_right, &ik_left},
      collision_(&collision),
      problem_(std::move(problem)) {
  if (ik_right.arm() != Arm::Right || ik_left.arm() != Arm::Left)
    throw InputError("AssemblySearch needs the right arm's IK solver first, then the left's");
  problem_.validate();
  for (int a = 0; a < 2; ++a) wrist_[a] = arm_wrist_bound(model, Arm(a));
}

SearchResult AssemblySearch::search(const SearchOptions& options,
                                    const Termination& termination) const {
  if (options.workers < 1)
    throw InputError("workers must be ≥ 1, got " + std::to_string(options.workers));
  if (options.max_solutions < 0)
    throw InputError("max_solutions must be ≥ 0 (0 = all), got " +
                     std::to_string(options.max_solutions));
  if (options.ik.max_attempts < 1) throw InputError("ik.max_attempts must be ≥ 1");
  const int n = static_cast<int>(problem_.candidates.size());
  for (std::size_t i = 0; i < options.candidate_order.size(); ++i) {
    const int c = options.candidate_order[i];
    if (c < 0 || c >= n)
      throw InputError("candidate_order[" + std::to_string(i) + "] = " + std::to_string(c) +
                       " is not a candidate index (0.." + std::to_string(n - 1) + ")");
  }
  const std::unique_ptr<SearchStrategy> strategy = make_strategy(options.method);
  SearchCore core(*this, *model_, ik_, *collision_, options, termination, *strategy);
  return core.run();
}

std::array<double, 4> AssemblySearch::score_terms(const AssemblySolution& s) const {
  const SearchOptions o;
  const Termination never;
  const std::unique_ptr<SearchStrategy> strategy = make_strategy(o.method);
  SearchCore core(*this, *model_, ik_, *collision_, o, never, *strategy);
  search_detail::Worker w = core.make_worker();
  return core.terms(w, s);
}

}  // namespace dualasm
