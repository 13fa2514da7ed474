// Path simplification: our shortcutting (MotionPlanner::simplify with the options plan() uses:
// the paper's 500 random shortcuts, range ratio 0.33) against OMPL's PathSimplifier on the same
// raw paths, the same validity checks (the bundled Nextage with its 2F-85 hands, a table and two
// posts) and the same motion-check resolution. Raw paths are planned once (RRT and RRTConnect,
// seeded) between IK key poses in front of and behind the posts; each simplifier then runs on
// them, with its own seed per path.
//
// Every simplified path then gets the dense check MotionPlanner runs on each result (check_path
// at the plan's resolution; its time is included for every method). A path that fails it, or
// comes out longer than the raw one, is replaced by the raw path, as MotionPlanner does. OMPL's
// shortcutPath keeps the pieces of old segments up to a new shortcut point without checking them
// at their new states, so its results can fail; ours re-checks those pieces.
//
// Columns: median and total time (ms); summed length (rad, 12-D) of what MotionPlanner would
// return and of the simplifiers' own results ("unchecked"); validity checks; returned paths that
// pass check_path; simplified paths rejected (failed the check / longer than the raw); time and
// length relative to ours. Exits 1 if a returned path fails the check.
//
//   bench_simplify_vs_ompl [--quick]     (built with -DDUALASM_BUILD_TESTS=ON)
#include <ompl/base/MotionValidator.h>
#include <ompl/base/PlannerTerminationCondition.h>
#include <ompl/base/ScopedState.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/StateValidityChecker.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/util/Console.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "dualasm/collision/collision_scene.h"
#include "dualasm/collision/hand_model.h"
#include "dualasm/collision/triangle_mesh.h"
#include "dualasm/kinematics/ik_solver.h"
#include "dualasm/kinematics/robot_model.h"
#include "dualasm/planning/joint_path.h"
#include "dualasm/planning/motion_planner.h"
#include "dualasm/planning/scene_validator.h"

namespace ob = ompl::base;
namespace og = ompl::geometric;
using namespace dualasm;
using Clock = std::chrono::steady_clock;

namespace {

const std::string kUrdf = DUALASM_SOURCE_DIR "/urdf/nextage_open_2f85.urdf";
constexpr double kTable = -0.19;  // m, table top (as in examples/cpp/cell_controller.cpp)

// The 2F-85 as meshes/robotiq_2f85/hand.json describes it (as examples/cpp/cell_controller.cpp
// builds it until C++ reads hand.json).
std::shared_ptr<const HandModel> robotiq_2f85() {
  const std::string dir = DUALASM_SOURCE_DIR "/meshes/robotiq_2f85/";
  std::vector<HandPiece> pieces = {
      {"coupling", load_mesh(dir + "coupling.stl"), 0, false},
      {"palm", load_mesh(dir + "palm.stl"), 0, false},
      {"finger_pos", load_mesh(dir + "finger.stl"), +1, false},
      {"finger_neg", load_mesh(dir + "finger.stl"), -1, true},
  };
  return std::make_shared<HandModel>("robotiq_2f85", std::move(pieces), 0.085);
}

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

TriangleMesh box_mesh(const Eigen::Vector3d& size) {
  TriangleMesh m;
  m.vertices.resize(8, 3);
  for (int i = 0; i < 8; ++i)
    m.vertices.row(i) << size.x() * (((i >> 2) & 1) - 0.5), size.y() * (((i >> 1) & 1) - 0.5),
        size.z() * ((i & 1) - 0.5);
  m.faces.resize(12, 3);
  m.faces << 0, 1, 3, 0, 3, 2, 4, 6, 7, 4, 7, 5, 0, 4, 5, 0, 5, 1, 2, 3, 7, 2, 7, 6, 0, 2, 6, 0, 6,
      4, 1, 5, 7, 1, 7, 3;
  return m;
}

Eigen::Isometry3d pointing_down(double x, double y, double z, double yaw) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
               Eigen::Vector3d(1, -1, -1).asDiagonal();
  T.translation() << x, y, z;
  return T;
}

/// Counts the scene checks of whichever simplifier runs.
class Counting : public StateValidator {
 public:
  explicit Counting(const StateValidator& v) : v_(v) {}
  bool is_valid(const Vector12& q) const override {
    ++checks;
    return v_.is_valid(q);
  }
  mutable std::atomic<long> checks{0};

 private:
  const StateValidator& v_;
};

Vector12 to_vector(const ob::State* s) {
  return Eigen::Map<const Vector12>(s->as<ob::RealVectorStateSpace::StateType>()->values);
}

/// OMPL's view of the same checks: states through the validator, motions at the same states
/// check_path visits (so both simplifiers pay the same per motion).
class Checker : public ob::StateValidityChecker {
 public:
  Checker(const ob::SpaceInformationPtr& si, const StateValidator& v)
      : ob::StateValidityChecker(si), v_(v) {}
  bool isValid(const ob::State* s) const override { return v_.is_valid(to_vector(s)); }

 private:
  const StateValidator& v_;
};

class Motion : public ob::MotionValidator {
 public:
  Motion(const ob::SpaceInformationPtr& si, const StateValidator& v, double resolution)
      : ob::MotionValidator(si), v_(v), resolution_(resolution) {}
  bool checkMotion(const ob::State* a, const ob::State* b) const override {
    const Vector12 qa = to_vector(a), qb = to_vector(b);
    const int n = segment_steps(qa, qb, resolution_);
    for (int i = 1; i <= n; ++i)
      if (!v_.is_valid(i == n ? qb : Vector12(qa + (qb - qa) * (double(i) / n)))) return false;
    return true;
  }
  bool checkMotion(const ob::State* a, const ob::State* b,
                   std::pair<ob::State*, double>& last) const override {
    const Vector12 qa = to_vector(a), qb = to_vector(b);
    const int n = segment_steps(qa, qb, resolution_);
    for (int i = 1; i <= n; ++i) {
      if (!v_.is_valid(i == n ? qb : Vector12(qa + (qb - qa) * (double(i) / n)))) {
        last.second = double(i - 1) / n;
        if (last.first) {
          const Vector12 q = qa + (qb - qa) * last.second;
          for (int k = 0; k < kDualDof; ++k)
            last.first->as<ob::RealVectorStateSpace::StateType>()->values[k] = q[k];
        }
        return false;
      }
    }
    return true;
  }

 private:
  const StateValidator& v_;
  double resolution_;
};

/// OMPL's simplifier with its own seed (the process-wide RNG::setSeed works once only).
class SeededSimplifier : public og::PathSimplifier {
 public:
  SeededSimplifier(const ob::SpaceInformationPtr& si, std::uint32_t seed) : og::PathSimplifier(si) {
    rng_.setLocalSeed(seed);
  }
};

ob::SpaceInformationPtr make_si(const RobotModel& robot, const StateValidator& v,
                                double resolution) {
  auto space = std::make_shared<ob::RealVectorStateSpace>(kDualDof);
  ob::RealVectorBounds bounds(kDualDof);
  for (Arm arm : {Arm::Right, Arm::Left})
    for (int k = 0; k < kArmDof; ++k) {
      bounds.setLow(arm_offset(arm) + k, robot.lower_limits(arm)[k]);
      bounds.setHigh(arm_offset(arm) + k, robot.upper_limits(arm)[k]);
    }
  space->setBounds(bounds);
  auto si = std::make_shared<ob::SpaceInformation>(space);
  si->setStateValidityChecker(std::make_shared<Checker>(si, v));
  si->setMotionValidator(std::make_shared<Motion>(si, v, resolution));
  si->setup();
  return si;
}

og::PathGeometric to_geometric(const ob::SpaceInformationPtr& si, const JointPath& path) {
  og::PathGeometric g(si);
  ob::ScopedState<> s(si->getStateSpace());
  for (const auto& q : path) {
    for (int k = 0; k < kDualDof; ++k) s[k] = q[k];
    g.append(s.get());
  }
  return g;
}

JointPath to_joint_path(const og::PathGeometric& g) {
  JointPath out;
  for (std::size_t i = 0; i < g.getStateCount(); ++i) out.push_back(to_vector(g.getState(i)));
  return out;
}

struct Outcome {
  std::vector<double> times;       // s per path (median over repeats)
  double length = 0.0;             // rad, summed over paths
  long checks = 0;                 // summed over paths (first repeat)
  int valid = 0;                   // results passing check_path
  int invalid = 0, longer = 0;     // results rejected (the raw path returned instead)
  double simplified_length = 0.0;  // rad, summed, before the check (rejected results too)
};

/// What MotionPlanner does with a simplified path that is longer than the raw one or fails
/// its dense check: keep the raw path. Counted separately.
struct Rejections {
  int invalid = 0, longer = 0;
  double simplified_length = 0.0;  ///< rad, of the simplifier's own result, before the check
};
using Method = std::function<JointPath(const JointPath&, std::uint32_t, Rejections&)>;

Method ompl_method(const ob::SpaceInformationPtr& si, const StateValidator& v, double resolution,
                   std::function<void(og::PathSimplifier&, og::PathGeometric&)> f) {
  return [si, &v, resolution, f](const JointPath& in, std::uint32_t seed, Rejections& rejected) {
    SeededSimplifier s(si, seed);
    og::PathGeometric g = to_geometric(si, in);
    f(s, g);
    JointPath out = to_joint_path(g);
    rejected.simplified_length = path_length(out);
    if (path_length(out) > path_length(in)) {
      ++rejected.longer;
      return in;
    }
    if (!check_path(v, out, resolution).valid) {
      ++rejected.invalid;
      return in;
    }
    return out;
  };
}

/// Runs every method on every raw path and prints the table; false if a result is invalid.
bool compare(const std::vector<JointPath>& raw, const MotionPlanner& planner,
             const ob::SpaceInformationPtr& si, const Counting& counting,
             const StateValidator& independent, const MotionPlannerOptions& po, int repeats) {
  const auto steps = static_cast<unsigned>(po.shortcut_attempts);
  const double res = po.resolution;
  const std::vector<std::pair<std::string, Method>> methods = {
      {"ours: shortcut x500",
       [&](const JointPath& in, std::uint32_t seed, Rejections& rejected) {
         MotionPlannerOptions o = po;
         o.seed = seed;
         JointPath s = planner.simplify(in, o, Termination(60.0));
         // Every segment is re-checked as it is shortened: the result passes check_path by
         // construction (simplify() would return its input otherwise).
         rejected.simplified_length = path_length(s);
         return s;
       }},
      {"OMPL shortcutPath x500", ompl_method(si, counting, res,
                                             [steps](og::PathSimplifier& s, og::PathGeometric& g) {
                                               s.shortcutPath(g, steps, steps, 0.33,
                                                              0.005);  // no early stop, like ours
                                             })},
      {"OMPL shortcutPath x2000", ompl_method(si, counting, res,
                                              [steps](og::PathSimplifier& s, og::PathGeometric& g) {
                                                s.shortcutPath(g, 4 * steps, 4 * steps, 0.33,
                                                               0.005);  // to equal length?
                                              })},
      {"OMPL shortcutPath default",
       ompl_method(si, counting, res,
                   [](og::PathSimplifier& s, og::PathGeometric& g) {
                     s.shortcutPath(g);  // steps and empty steps = the number of states
                   })},
      {"OMPL simplify(ptc 1 s)", ompl_method(si, counting, res,
                                             [](og::PathSimplifier& s, og::PathGeometric& g) {
                                               s.simplify(
                                                   g, ob::timedPlannerTerminationCondition(1.0));
                                             })},
      {"OMPL simplifyMax",
       ompl_method(si, counting, res,
                   [](og::PathSimplifier& s, og::PathGeometric& g) { s.simplifyMax(g); })},
  };
  std::vector<Outcome> out(methods.size());
  for (std::size_t m = 0; m < methods.size(); ++m) {
    for (std::size_t p = 0; p < raw.size(); ++p) {
      std::vector<double> t;
      for (int rep = 0; rep < repeats; ++rep) {
        Rejections rejected;
        const long c0 = counting.checks.load();
        const auto t0 = Clock::now();
        const JointPath s = methods[m].second(raw[p], static_cast<std::uint32_t>(p + 1), rejected);
        t.push_back(seconds_since(t0));
        if (rep > 0) continue;
        out[m].checks += counting.checks.load() - c0;
        out[m].length += path_length(s);
        out[m].invalid += rejected.invalid;
        out[m].longer += rejected.longer;
        out[m].simplified_length += rejected.simplified_length;
        out[m].valid += check_path(independent, s, res).valid && s.front() == raw[p].front() &&
                        s.back() == raw[p].back();
      }
      out[m].times.push_back(median(t));
    }
  }
  std::printf("%-26s %11s %10s %12s %10s %8s %7s %16s %7s %7s\n", "method", "median (ms)",
              "total (ms)", "length (rad)", "unchecked", "checks", "valid", "invalid / longer",
              "time", "length");
  double ours_total = 0.0;
  for (double x : out[0].times) ours_total += x;
  bool all_valid = true;
  for (std::size_t m = 0; m < methods.size(); ++m) {
    double total = 0.0;
    for (double x : out[m].times) total += x;
    std::printf("%-26s %11.2f %10.1f %12.2f %10.2f %8ld %3d/%-3zu %9d / %-4d %6.2fx %6.3fx\n",
                methods[m].first.c_str(), 1e3 * median(out[m].times), 1e3 * total, out[m].length,
                out[m].simplified_length, out[m].checks, out[m].valid, raw.size(), out[m].invalid,
                out[m].longer, total / ours_total, out[m].length / out[0].length);
    all_valid = all_valid && out[m].valid == static_cast<int>(raw.size());
  }
  return all_valid;
}

}  // namespace

int main(int argc, char** argv) {
  const bool quick = argc > 1 && std::strcmp(argv[1], "--quick") == 0;
  const int n_pairs = quick ? 2 : 10, repeats = quick ? 1 : 3;
  ompl::msg::setLogLevel(ompl::msg::LOG_WARN);

  auto robot = std::make_shared<const RobotModel>(RobotModel::from_urdf_file(kUrdf));
  CollisionScene scene(robot, robotiq_2f85());
  // The SRDF's two always-overlapping pairs (urdf/nextage_open_2f85.srdf).
  scene.allow("CHEST_JOINT0_Link", "LARM_JOINT1_Link");
  scene.allow("CHEST_JOINT0_Link", "RARM_JOINT1_Link");
  scene.set_table(kTable, {0.8, 1.4}, {0.55, 0.0});
  for (const double y : {-0.2, 0.2}) {  // a post in front of each hand
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() << 0.45, y, kTable + 0.125;
    scene.add_object(y < 0 ? "post_right" : "post_left", box_mesh({0.04, 0.04, 0.25}), T);
  }
  const SceneValidator scene_validator(scene);

  // Key poses: both hands pointing down, alternately in front of and behind the posts.
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const IkSolver ik_r(*robot, Arm::Right), ik_l(*robot, Arm::Left);
  auto ws_r = ik_r.make_workspace(), ws_l = ik_l.make_workspace();
  Vector12 home;
  home << -0.6, 0, -100, 15.2, 9.4, 3.2, 0.6, 0, -100, -15.2, 9.4, -3.2;  // deg
  home *= M_PI / 180.0;
  if (!scene_validator.is_valid(home)) {
    std::fprintf(stderr, "the initial pose is in collision\n");
    return 1;
  }
  std::vector<Vector12> keys{home};
  for (int k = 0; keys.size() < static_cast<std::size_t>(n_pairs) + 1 && k < 400; ++k) {
    const double x = keys.size() % 2 ? 0.56 + 0.06 * u(rng) : 0.26 + 0.06 * u(rng);
    const double z = kTable + 0.1 + 0.1 * u(rng), yaw = M_PI / 2 + 0.6 * (u(rng) - 0.5);
    const double y = 0.14 + 0.12 * u(rng);
    Vector12 q = keys.back();
    IkOptions o;
    o.seed = static_cast<std::uint64_t>(k);
    const Vector6 sr = q.head<6>(), sl = q.tail<6>();
    const IkResult r = ik_r.solve(pointing_down(x, -y, z, yaw), &sr, o, *ws_r);
    const IkResult l = ik_l.solve(pointing_down(x, y, z, -yaw), &sl, o, *ws_l);
    if (!r.ok || !l.ok) continue;
    q << r.q, l.q;
    if (scene_validator.is_valid(q)) keys.push_back(q);
  }

  MotionPlannerOptions po;  // MotionPlanner's defaults: 500 shortcuts, 0.02 rad
  std::printf(
      "Path simplification on the bundled robot: ours (MotionPlanner::simplify, %d shortcuts)\n"
      "vs OMPL's PathSimplifier, %zu start/goal pairs, resolution %.3f rad, median of %d "
      "run(s)%s\n",
      po.shortcut_attempts, keys.size() - 1, po.resolution, repeats,
      quick ? " (--quick: too few paths to mean much)" : "");
  const Counting counting(scene_validator);
  const MotionPlanner planner(*robot, counting);
  const auto si = make_si(*robot, counting, po.resolution);
  bool all_valid = true;
  for (const PlannerType type : {PlannerType::Rrt, PlannerType::RrtConnect}) {
    std::vector<JointPath> raw;
    for (std::size_t i = 0; i + 1 < keys.size(); ++i) {
      MotionPlannerOptions o = po;
      o.planner = type;
      o.seed = i;
      o.shortcut_attempts = 0;
      // 5 s: RRT sometimes stalls for good (see motion_planner.h on range)
      const MotionPlanResult r =
          MotionPlanner(*robot, scene_validator).plan(keys[i], keys[i + 1], o, Termination(5.0));
      if (r.status == Status::Success) raw.push_back(r.raw_path);
    }
    std::printf("\n%s: %zu raw paths, %.2f rad in all\n", to_string(type), raw.size(), [&] {
      double l = 0.0;
      for (const auto& p : raw) l += path_length(p);
      return l;
    }());
    if (!raw.empty())
      all_valid = compare(raw, planner, si, counting, scene_validator, po, repeats) && all_valid;
  }
  // Every returned path must pass the dense check (a failing result falls back to the raw).
  return all_valid ? 0 : 1;
}
