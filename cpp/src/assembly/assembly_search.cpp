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

/// The wrist bound of an arm: the origin of its last joint's link is fixed in the TCP frame,
/// and lies at most the sum of the link offsets on the path down from the first joint's link
/// away from that link's origin (a revolute joint turns its child about the child's origin).
WristBound arm_wrist_bound(const RobotModel& model, Arm arm) {
  WristBound b;
  b.radius = std::numeric_limits<double>::infinity();
  const auto& links = model.links();
  int first = -1, last = -1;
  for (std::size_t l = 0; l < links.size(); ++l) {
    if (links[l].q_index == arm_offset(arm)) first = static_cast<int>(l);
    if (links[l].q_index == arm_offset(arm) + kArmDof - 1) last = static_cast<int>(l);
  }
  if (first < 0 || last < 0) return b;
  double sum = 0.0;
  int l = last;
  for (; l >= 0 && l != first; l = links[static_cast<std::size_t>(l)].parent) {
    const LinkInfo& li = links[static_cast<std::size_t>(l)];
    if (li.joint_type == JointType::Prismatic) return b;
    sum += li.T_parent_joint.translation().norm();
  }
  if (l != first) return b;
  // The tip must be a fixed descendant of the last joint's link.
  const int tip = model.link_index(model.tcp_link(arm));
  int t = tip;
  for (; t >= 0 && t != last; t = links[static_cast<std::size_t>(t)].parent)
    if (links[static_cast<std::size_t>(t)].joint_type != JointType::Fixed) return b;
  if (t != last) return b;
  const Vector12 q12 = Vector12::Zero();
  const Eigen::Isometry3d T_tip = model.link_pose(links[static_cast<std::size_t>(tip)].name, q12);
  const Eigen::Isometry3d T_last = model.link_pose(links[static_cast<std::size_t>(last)].name, q12);
  b.p_tcp_wrist = (T_tip.inverse() * T_last).translation();
  b.shoulder = model.link_pose(links[static_cast<std::size_t>(first)].name, q12).translation();
  b.radius = sum + 1e-3;  // IK answers are within its tolerance (≪ 1 mm) of the target
  return b;
}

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
