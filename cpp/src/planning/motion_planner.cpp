#include "dualasm/planning/motion_planner.h"

#include <ompl/base/MotionValidator.h>
#include <ompl/base/PlannerTerminationCondition.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/StateValidityChecker.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/planners/prm/PRM.h>
#include <ompl/geometric/planners/rrt/BiTRRT.h>
#include <ompl/geometric/planners/rrt/RRT.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/util/Console.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <mutex>
#include <random>
#include <sstream>

#include "dualasm/core/errors.h"
#include "dualasm/kinematics/robot_model.h"

namespace ob = ompl::base;
namespace og = ompl::geometric;

namespace dualasm {
namespace {

using Clock = std::chrono::steady_clock;
using RvState = ob::RealVectorStateSpace::StateType;

constexpr int kShortcutChunk = 25;  // attempts between time-budget checks

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// splitmix64: independent 32-bit seeds for each random stream of one plan.
std::uint32_t stream_seed(std::uint64_t seed, std::uint64_t stream) {
  std::uint64_t z = seed + 0x9e3779b97f4a7c15ULL * (stream + 1);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  z ^= z >> 31;
  return static_cast<std::uint32_t>(z ^ (z >> 32));
}

Vector12 to_vector(const ob::State* s) {
  return Eigen::Map<const Vector12>(s->as<RvState>()->values);
}

void to_state(const Vector12& q, ob::State* s) {
  Eigen::Map<Vector12>(s->as<RvState>()->values) = q;
}

/// Counts calls to the user's validator (thread safe). With a stop condition (the plan's
/// termination, polled every kStopPoll calls), every state is invalid once it has
/// fired: a long motion check, a shortcut or a path re-check at a fine resolution then ends at
/// once, and nothing that was not checked passes as valid.
class CountedValidator {
 public:
  explicit CountedValidator(const StateValidator& v) : v_(v) {}
  bool operator()(const Vector12& q) const {
    if (stopped_.load(std::memory_order_relaxed)) return false;
    const long n = checks_.fetch_add(1, std::memory_order_relaxed);
    if (stop_ && n % kStopPoll == 0 && stop_()) {
      stopped_ = true;
      return false;
    }
    return v_.is_valid(q);
  }
  long checks() const { return checks_.load(); }
  /// Not thread safe: set between planning stages.
  void set_stop(std::function<bool()> stop) {
    stop_ = std::move(stop);
    stopped_ = false;
  }
  bool stopped() const { return stopped_.load(); }

 private:
  static constexpr long kStopPoll = 64;
  const StateValidator& v_;
  std::function<bool()> stop_;
  mutable std::atomic<long> checks_{0};
  mutable std::atomic<bool> stopped_{false};
};

class ValidityChecker : public ob::StateValidityChecker {
 public:
  ValidityChecker(const ob::SpaceInformationPtr& si, const CountedValidator& v)
      : ob::StateValidityChecker(si), v_(v) {}
  bool isValid(const ob::State* s) const override { return v_(to_vector(s)); }

 private:
  const CountedValidator& v_;
};

/// Whether the straight motion a → b is valid at `resolution`: the states check_path visits
/// (b included, a assumed valid), in bisection order so that collisions are found early.
bool motion_valid(const CountedValidator& v, const Vector12& a, const Vector12& b,
                  double resolution) {
  if (!v(b)) return false;
  const int n = segment_steps(a, b, resolution);
  if (n < 2) return true;
  std::vector<std::pair<int, int>> intervals{{1, n - 1}};
  for (std::size_t k = 0; k < intervals.size(); ++k) {
    const auto [lo, hi] = intervals[k];
    const int mid = (lo + hi) / 2;
    const double t = static_cast<double>(mid) / n;
    if (!v(Vector12(a + t * (b - a)))) return false;
    if (lo < mid) intervals.emplace_back(lo, mid - 1);
    if (mid < hi) intervals.emplace_back(mid + 1, hi);
  }
  return true;
}

/// Checks a motion at equal steps of at most `resolution` rad per joint (the same states
/// check_path visits), in bisection order so that collisions are found early.
class JointMotionValidator : public ob::MotionValidator {
 public:
  JointMotionValidator(const ob::SpaceInformationPtr& si, const CountedValidator& v,
                       double resolution)
      : ob::MotionValidator(si), v_(v), resolution_(resolution) {}

  bool checkMotion(const ob::State* s1, const ob::State* s2) const override {
    return motion_valid(v_, to_vector(s1), to_vector(s2), resolution_);
  }

  bool checkMotion(const ob::State* s1, const ob::State* s2,
                   std::pair<ob::State*, double>& last_valid) const override {
    const Vector12 a = to_vector(s1), b = to_vector(s2);
    const int n = segment_steps(a, b, resolution_);
    for (int i = 1; i <= n; ++i) {
      const double t = static_cast<double>(i) / n;
      const Vector12 q = i == n ? b : Vector12(a + t * (b - a));
      if (!v_(q)) {
        const double t_ok = static_cast<double>(i - 1) / n;
        last_valid.second = t_ok;
        if (last_valid.first) to_state(a + t_ok * (b - a), last_valid.first);
        return false;
      }
    }
    return true;
  }

 private:
  const CountedValidator& v_;
  double resolution_;
};

/// OMPL's uniform sampler with its own seed (OMPL's RNG::setSeed only works once per process).
class SeededSampler : public ob::RealVectorStateSampler {
 public:
  SeededSampler(const ob::StateSpace* space, std::uint32_t seed)
      : ob::RealVectorStateSampler(space) {
    rng_.setLocalSeed(seed);
  }
};

/// An OMPL planner whose own random stream (goal bias, ...) is seeded per plan.
template <class P>
class Seeded : public P {
 public:
  Seeded(const ob::SpaceInformationPtr& si, std::uint32_t seed) : P(si) {
    this->rng_.setLocalSeed(seed);
  }
};

/// BiTRRT draws only from the state sampler.
class SeededBiTrrt : public og::BiTRRT {
 public:
  SeededBiTrrt(const ob::SpaceInformationPtr& si, std::uint32_t) : og::BiTRRT(si) {}
};

class SeededSimplifier : public og::PathSimplifier {
 public:
  SeededSimplifier(const ob::SpaceInformationPtr& si, std::uint32_t seed) : og::PathSimplifier(si) {
    rng_.setLocalSeed(seed);
  }
};

ob::PlannerPtr make_planner(const ob::SpaceInformationPtr& si, const MotionPlannerOptions& o) {
  const std::uint32_t seed = stream_seed(o.seed, 1);
  const double range = o.range > 0 ? o.range : 0.0;
  switch (o.planner) {
    case PlannerType::Rrt: {
      auto p = std::make_shared<Seeded<og::RRT>>(si, seed);
      p->setGoalBias(o.goal_bias);
      if (range > 0) p->setRange(range);
      return p;
    }
    case PlannerType::RrtConnect: {
      auto p = std::make_shared<Seeded<og::RRTConnect>>(si, seed);
      if (range > 0) p->setRange(range);
      return p;
    }
    case PlannerType::BiTrrt: {
      auto p = std::make_shared<SeededBiTrrt>(si, seed);
      if (range > 0) p->setRange(range);
      return p;
    }
    case PlannerType::RrtStar: {
      auto p = std::make_shared<Seeded<og::RRTstar>>(si, seed);
      p->setGoalBias(o.goal_bias);
      if (range > 0) p->setRange(range);
      return p;
    }
    case PlannerType::Prm:
      return std::make_shared<Seeded<og::PRM>>(si, seed);
  }
  throw InputError("unknown planner type");
}

JointPath to_joint_path(const og::PathGeometric& path) {
  JointPath out;
  out.reserve(path.getStateCount());
  for (std::size_t i = 0; i < path.getStateCount(); ++i) out.push_back(to_vector(path.getState(i)));
  return out;
}

/// Everything OMPL needs for one query; built fresh per call.
struct Setup {
  Setup(const Vector12& lower, const Vector12& upper, const StateValidator& validator,
        const MotionPlannerOptions& o)
      : counted(validator) {
    static std::once_flag quiet;
    std::call_once(quiet, [] { ompl::msg::setLogLevel(ompl::msg::LOG_WARN); });
    auto space = std::make_shared<ob::RealVectorStateSpace>(kDualDof);
    ob::RealVectorBounds bounds(kDualDof);
    for (int i = 0; i < kDualDof; ++i) {
      bounds.setLow(i, lower[i]);
      bounds.setHigh(i, upper[i]);
    }
    space->setBounds(bounds);
    // k-th sampler of this plan gets stream 100 + k: deterministic in allocation order.
    auto count = std::make_shared<std::atomic<std::uint64_t>>(0);
    const std::uint64_t seed = o.seed;
    space->setStateSamplerAllocator([seed, count](const ob::StateSpace* s) {
      return std::make_shared<SeededSampler>(s, stream_seed(seed, 100 + (*count)++));
    });
    si = std::make_shared<ob::SpaceInformation>(space);
    si->setStateValidityChecker(std::make_shared<ValidityChecker>(si, counted));
    si->setMotionValidator(std::make_shared<JointMotionValidator>(si, counted, o.resolution));
    // No setLongestValidSegmentFraction: motions are checked by JointMotionValidator, and a
    // small fraction breaks BiTRRT's extension (it never connects).
    si->setup();
  }
  CountedValidator counted;
  ob::SpaceInformationPtr si;
};

void check_options(const MotionPlannerOptions& o) {
  check_resolution(o.resolution, "resolution");
  if (!(o.goal_bias >= 0 && o.goal_bias <= 1))
    throw InputError("goal_bias must be in [0, 1], got " + std::to_string(o.goal_bias));
  if (!(o.range >= 0) || !std::isfinite(o.range))
    throw InputError("range must be ≥ 0 rad (0 = the planner's default), got " +
                     std::to_string(o.range));
  if (o.shortcut_attempts < 0)
    throw InputError("shortcut_attempts must be ≥ 0, got " + std::to_string(o.shortcut_attempts));
  if (!(o.shortcut_resolution > 0) || !std::isfinite(o.shortcut_resolution))
    throw InputError("shortcut_resolution must be > 0 rad, got " +
                     std::to_string(o.shortcut_resolution));
  if (!(o.shortcut_range_ratio > 0 && o.shortcut_range_ratio <= 1))
    throw InputError("shortcut_range_ratio must be in (0, 1], got " +
                     std::to_string(o.shortcut_range_ratio));
  if (o.smooth_steps < 0)
    throw InputError("smooth_steps must be ≥ 0, got " + std::to_string(o.smooth_steps));
  if (o.max_iterations < 0)
    throw InputError("max_iterations must be ≥ 0, got " + std::to_string(o.max_iterations));
}

std::string joint_name(int i) {
  return std::string(i < kArmDof ? "RARM_JOINT" : "LARM_JOINT") + std::to_string(i % kArmDof);
}

/// "" when q is inside [lower, upper], else a message naming the joint.
std::string limit_violation(const Vector12& q, const Vector12& lower, const Vector12& upper) {
  for (int i = 0; i < kDualDof; ++i) {
    if (q[i] < lower[i] - 1e-9 || q[i] > upper[i] + 1e-9) {
      std::ostringstream s;
      s << joint_name(i) << " = " << q[i] << " rad is outside its limits [" << lower[i] << ", "
        << upper[i] << "]";
      return s.str();
    }
  }
  return "";
}

std::string pairs_text(const std::vector<CollisionPair>& pairs) {
  std::string s;
  for (const auto& p : pairs) s += (s.empty() ? "" : ", ") + p.first + " – " + p.second;
  return s;
}

/// The paper's random shortcutting: join two random points of the path by a straight motion
/// when that is valid and shorter. Unlike OMPL's shortcutPath, the pieces of the old segments
/// that are kept up to the new points are re-checked too (their check states differ from the
/// old segment's), so every segment of the result passes check_path.
void shortcut(JointPath& path, const CountedValidator& v, const MotionPlannerOptions& o,
              double resolution, std::mt19937_64& rng, int attempts) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<double> cum;
  for (int k = 0; k < attempts; ++k) {
    if (path.size() < 3) return;
    cum.assign(path.size(), 0.0);
    for (std::size_t i = 1; i < path.size(); ++i)
      cum[i] = cum[i - 1] + (path[i] - path[i - 1]).norm();
    const double L = cum.back();
    if (!(L > 0)) return;
    double t1 = unit(rng) * L;
    double t2 = std::clamp(t1 + (2.0 * unit(rng) - 1.0) * o.shortcut_range_ratio * L, 0.0, L);
    if (t1 > t2) std::swap(t1, t2);
    const double snap = 0.005 * L;
    // A point on the path: the vertex `index` (interior = false) or a point inside segment
    // `index` → index + 1.
    struct Point {
      int index;
      bool interior;
      Vector12 q;
    };
    const auto locate = [&](double t) {
      const auto it = std::upper_bound(cum.begin(), cum.end(), t);
      int i = static_cast<int>(std::distance(cum.begin(), it)) - 1;
      i = std::clamp(i, 0, static_cast<int>(path.size()) - 2);
      if (t - cum[i] < snap) return Point{i, false, path[i]};
      if (cum[i + 1] - t < snap) return Point{i + 1, false, path[i + 1]};
      const double f = (t - cum[i]) / (cum[i + 1] - cum[i]);
      return Point{i, true, Vector12(path[i] + f * (path[i + 1] - path[i]))};
    };
    const Point p1 = locate(t1), p2 = locate(t2);
    const int keep_before = p1.index;                              // last vertex kept before p1
    const int keep_after = p2.interior ? p2.index + 1 : p2.index;  // first vertex kept after p2
    if (keep_after - keep_before < 2) continue;                    // same segment: nothing to gain
    const double old_piece = (t2 - t1);
    const double new_piece = (p2.q - p1.q).norm();
    if (!(new_piece < old_piece - 1e-9)) continue;
    if (p1.interior && !motion_valid(v, path[keep_before], p1.q, resolution)) continue;
    if (!motion_valid(v, p1.q, p2.q, resolution)) continue;
    if (p2.interior && !motion_valid(v, p2.q, path[keep_after], resolution)) continue;
    JointPath next(path.begin(), path.begin() + keep_before + 1);
    if (p1.interior) next.push_back(p1.q);
    if (p2.interior) next.push_back(p2.q);
    next.insert(next.end(), path.begin() + keep_after, path.end());
    path.swap(next);
  }
}

og::PathGeometric to_geometric(const ob::SpaceInformationPtr& si, const JointPath& path) {
  og::PathGeometric out(si);
  ob::ScopedState<> s(si->getStateSpace());
  for (const auto& q : path) {
    to_state(q, s.get());
    out.append(s.get());
  }
  return out;
}

/// Shortcut / reduce / smooth `path` in place until `stop()`; true when cut short. Each stage
/// is kept only if the whole path passes check_path (OMPL's reduceVertices and smoothBSpline
/// keep sub-segments unchecked; a stage that fails the check is undone).
bool simplify_path(const ob::SpaceInformationPtr& si, const CountedValidator& v, JointPath& path,
                   const MotionPlannerOptions& o, const std::function<bool()>& stop) {
  FunctionValidator recheck([&v](const Vector12& q) { return v(q); });
  // Shortcut at the coarser spacing first; the result must pass at o.resolution, else the
  // shortcuts are redone at o.resolution from the same path and seed.
  const auto shortcut_all = [&](JointPath& p, double resolution) {
    std::mt19937_64 rng(stream_seed(o.seed, 2));
    for (int done = 0; done < o.shortcut_attempts;) {
      if (stop()) return false;
      const int n = std::min(kShortcutChunk, o.shortcut_attempts - done);
      shortcut(p, v, o, resolution, rng, n);
      done += n;
    }
    return true;
  };
  bool shortened = false;
  if (o.shortcut_resolution > o.resolution) {
    JointPath coarse = path;
    if (!shortcut_all(coarse, o.shortcut_resolution)) return true;  // unchecked: not kept
    shortened = check_path(recheck, coarse, o.resolution).valid;
    if (shortened) path.swap(coarse);
  }
  if (!shortened && !shortcut_all(path, o.resolution)) return true;
  const auto ompl_stage =
      [&](const std::function<void(og::PathSimplifier&, og::PathGeometric&)>& step) {
        SeededSimplifier simplifier(si, stream_seed(o.seed, 3));
        og::PathGeometric g = to_geometric(si, path);
        step(simplifier, g);
        JointPath candidate = to_joint_path(g);
        candidate.front() = path.front();
        candidate.back() = path.back();
        if (path_length(candidate) <= path_length(path) + 1e-12 &&
            check_path(recheck, candidate, o.resolution).valid)
          path.swap(candidate);
      };
  if (o.reduce_vertices) {
    if (stop()) return true;
    ompl_stage([](og::PathSimplifier& s, og::PathGeometric& g) { s.reduceVertices(g); });
  }
  if (o.smooth && o.smooth_steps > 0) {
    if (stop()) return true;
    const auto steps = static_cast<unsigned>(o.smooth_steps);
    SeededSimplifier simplifier(si, stream_seed(o.seed, 3));
    og::PathGeometric g = to_geometric(si, path);
    simplifier.smoothBSpline(g, steps);
    JointPath candidate = to_joint_path(g);
    candidate.front() = path.front();
    candidate.back() = path.back();
    // Smoothing may lengthen a shortcut path slightly; it is kept when valid.
    if (check_path(recheck, candidate, o.resolution).valid) path.swap(candidate);
  }
  return false;
}

}  // namespace

PlannerType planner_from_string(const std::string& name) {
  if (name == "rrt") return PlannerType::Rrt;
  if (name == "rrtconnect") return PlannerType::RrtConnect;
  if (name == "bitrrt") return PlannerType::BiTrrt;
  if (name == "rrtstar") return PlannerType::RrtStar;
  if (name == "prm") return PlannerType::Prm;
  throw InputError("unknown planner \"" + name +
                   "\"; expected one of rrt, rrtconnect, bitrrt, rrtstar, prm");
}

const char* to_string(PlannerType type) {
  switch (type) {
    case PlannerType::Rrt:
      return "rrt";
    case PlannerType::RrtConnect:
      return "rrtconnect";
    case PlannerType::BiTrrt:
      return "bitrrt";
    case PlannerType::RrtStar:
      return "rrtstar";
    case PlannerType::Prm:
      return "prm";
  }
  return "?";
}

MotionPlanner::MotionPlanner(const RobotModel& model, const StateValidator& validator)
    : validator_(&validator) {
  for (Arm arm : {Arm::Right, Arm::Left}) {
    lower_.segment<kArmDof>(arm_offset(arm)) = model.lower_limits(arm);
    upper_.segment<kArmDof>(arm_offset(arm)) = model.upper_limits(arm);
  }
}

MotionPlanner::MotionPlanner(const Vector12& lower, const Vector12& upper,
                             const StateValidator& validator)
    : lower_(lower), upper_(upper), validator_(&validator) {
  require_finite(lower, "lower");
  require_finite(upper, "upper");
  for (int i = 0; i < kDualDof; ++i) {
    if (!(lower[i] < upper[i]))
      throw InputError("joint bounds of " + joint_name(i) + " are inverted or empty: [" +
                       std::to_string(lower[i]) + ", " + std::to_string(upper[i]) + "]");
  }
}

MotionPlanResult MotionPlanner::plan(const Vector12& start, const Vector12& goal,
                                     const MotionPlannerOptions& o,
                                     const Termination& termination) const {
  const auto t0 = Clock::now();
  check_options(o);
  require_finite(start, "q_start");
  require_finite(goal, "q_goal");
  const double budget = termination.remaining();  // s, for messages and the check's grace
  MotionPlanResult r;
  const auto finish = [&](Status status, std::string message) {
    r.status = status;
    r.message = std::move(message);
    r.total_time = seconds_since(t0);
    return r;
  };

  // Start and goal: limits first, then validity (with the colliding pairs).
  if (auto v = limit_violation(start, lower_, upper_); !v.empty())
    return finish(Status::InvalidStart, "start: " + v);
  if (auto v = limit_violation(goal, lower_, upper_); !v.empty())
    return finish(Status::InvalidGoal, "goal: " + v);
  r.validity_checks += 2;
  if (!validator_->is_valid(start)) {
    r.colliding_pairs = validator_->describe_collision(start);
    return finish(Status::InvalidStart,
                  "start is in collision" +
                      (r.colliding_pairs.empty() ? "" : ": " + pairs_text(r.colliding_pairs)));
  }
  if (!validator_->is_valid(goal)) {
    r.colliding_pairs = validator_->describe_collision(goal);
    return finish(Status::InvalidGoal,
                  "goal is in collision" +
                      (r.colliding_pairs.empty() ? "" : ": " + pairs_text(r.colliding_pairs)));
  }

  if (termination.should_stop()) {
    const Status why = termination.reason();
    return finish(why, why == Status::Cancelled ? "cancelled before planning"
                                                : "the time budget ran out before planning");
  }
  Setup setup(lower_, upper_, *validator_, o);
  std::atomic<bool> out_of_iterations{false};
  std::atomic<long> iterations{0};
  // OMPL's termination condition: the caller's termination and max_iterations.
  const std::function<bool()> stop = [&] {
    if (o.max_iterations > 0 && ++iterations > o.max_iterations) out_of_iterations = true;
    return out_of_iterations || termination.should_stop();
  };
  // Simplification: the same termination, but not the planner's iteration count. Every
  // validity check polls it too: one motion at a fine resolution is many thousand checks,
  // longer than the planner's own polling between iterations.
  const std::function<bool()> stop_simplifying = [&] { return termination.should_stop(); };
  setup.counted.set_stop(stop_simplifying);
  const auto cancelled = [&] { return termination.reason() == Status::Cancelled; };

  auto pdef = std::make_shared<ob::ProblemDefinition>(setup.si);
  {
    ob::ScopedState<> s(setup.si->getStateSpace()), g(setup.si->getStateSpace());
    to_state(start, s.get());
    to_state(goal, g.get());
    pdef->setStartAndGoalStates(s, g, 1e-9);
  }
  ob::PlannerPtr planner = make_planner(setup.si, o);
  planner->setProblemDefinition(pdef);
  planner->setup();
  const auto t_plan = Clock::now();
  const ob::PlannerStatus status = planner->solve(ob::PlannerTerminationCondition(stop));
  r.planning_time = seconds_since(t_plan);
  const auto collect_checks = [&] { r.validity_checks += setup.counted.checks(); };

  if (cancelled()) {
    collect_checks();
    return finish(Status::Cancelled,
                  "cancelled after " + std::to_string(r.planning_time) + " s of planning");
  }
  // A stopped validator answers "invalid": OMPL may then reject the start it was handed.
  const bool stopped = setup.counted.stopped() && !pdef->hasExactSolution();
  if (status == ob::PlannerStatus::INVALID_START && !stopped) {
    collect_checks();
    return finish(Status::InvalidStart, "OMPL rejected the start state");
  }
  if (!stopped && (status == ob::PlannerStatus::INVALID_GOAL ||
                   status == ob::PlannerStatus::UNRECOGNIZED_GOAL_TYPE)) {
    collect_checks();
    return finish(Status::InvalidGoal, "OMPL rejected the goal state");
  }
  if (!stopped && (status == ob::PlannerStatus::CRASH || status == ob::PlannerStatus::ABORT)) {
    collect_checks();
    return finish(Status::Infeasible, std::string("OMPL's planner stopped: ") + status.asString());
  }
  if (!pdef->hasExactSolution()) {
    collect_checks();
    std::ostringstream s;
    s << "no path within ";
    if (out_of_iterations)
      s << o.max_iterations << " iterations";
    else
      s << "the time budget (" << std::setprecision(3) << budget << " s)";
    s << " (" << to_string(o.planner) << ", " << setup.counted.checks() << " validity checks)";
    return finish(Status::Timeout, s.str());
  }

  const auto& solution = static_cast<const og::PathGeometric&>(*pdef->getSolutionPath());
  r.raw_path = to_joint_path(solution);
  if (r.raw_path.back() != goal) r.raw_path.push_back(goal);  // within the 1e-9 goal threshold
  r.raw_length = path_length(r.raw_path);

  const auto t_simplify = Clock::now();
  r.path = r.raw_path;
  r.path.front() = start;
  r.simplification_cut_short = simplify_path(setup.si, setup.counted, r.path, o, stop_simplifying);
  r.simplification_time = seconds_since(t_simplify);
  r.length = path_length(r.path);

  // Independent dense re-check of what is returned, once: the simplified path, or the raw one
  // when that is shorter or the simplified path fails. Never return a path longer than the raw.
  // The check gets a short grace past the deadline (it is normally milliseconds); when that
  // runs out too, or the termination is cancelled, no path is returned: it is not known to be
  // valid.
  auto check_deadline = Clock::time_point::max();
  if (termination.deadline() != Clock::time_point::max()) {
    const auto grace = std::chrono::duration_cast<Clock::duration>(
        std::chrono::duration<double>(std::min(0.25, 0.1 + 0.05 * budget)));
    check_deadline = std::max(termination.deadline(), Clock::now()) + grace;
  }
  setup.counted.set_stop([&] { return cancelled() || Clock::now() >= check_deadline; });
  const CountedValidator& counted = setup.counted;
  FunctionValidator recheck([&counted](const Vector12& q) { return counted(q); });
  const auto densely_valid = [&](const JointPath& p) {
    return check_path(recheck, p, o.resolution).valid;
  };
  bool checked_valid = r.length <= r.raw_length && densely_valid(r.path);
  if (!checked_valid && !counted.stopped()) {
    r.path = r.raw_path;
    r.length = r.raw_length;
    checked_valid = densely_valid(r.path);
  }
  if (counted.stopped()) {
    collect_checks();
    r.path.clear();
    if (cancelled()) return finish(Status::Cancelled, "cancelled in the final path check");
    std::ostringstream s;
    s << "the time budget (" << std::setprecision(3) << budget
      << " s) ran out in the final check of the path at resolution " << o.resolution << " rad";
    return finish(Status::Timeout, s.str());
  }
  if (!checked_valid) {
    collect_checks();
    r.path.clear();
    return finish(Status::Infeasible,
                  "the planner's path failed the dense re-check: is the validator deterministic?");
  }
  collect_checks();
  if (cancelled()) return finish(Status::Cancelled, "cancelled while simplifying");
  return finish(Status::Success,
                r.simplification_cut_short ? "simplification cut short by the time budget" : "");
}

JointPath MotionPlanner::simplify(const JointPath& input, const MotionPlannerOptions& o,
                                  const Termination& termination) const {
  check_options(o);
  if (input.size() < 3) return input;
  Setup setup(lower_, upper_, *validator_, o);
  JointPath out = input;
  const std::function<bool()> stop = [&] { return termination.should_stop(); };
  setup.counted.set_stop(stop);  // a stopped check is a failed one: `input` is returned
  simplify_path(setup.si, setup.counted, out, o, stop);
  const CountedValidator& counted = setup.counted;
  FunctionValidator recheck([&counted](const Vector12& q) { return counted(q); });
  if (path_length(out) > path_length(input) || !check_path(recheck, out, o.resolution).valid)
    return input;
  return out;
}

}  // namespace dualasm
