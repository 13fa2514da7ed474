#pragma once
// Inverse kinematics for one arm: damped least squares on KDL's FK and Jacobian, started from
// the caller's seed and then from the nearest entries of a precomputed seed table, with random
// restarts inside the joint limits and KDL's LMA solver as a fallback. The budget is a count of
// attempts, so answers depend on the seed alone, never on the machine's load; a Termination
// only caps the time and stops on cancel.
#include <Eigen/Geometry>
#include <cstdint>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainiksolverpos_lma.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <memory>
#include <random>
#include <vector>

#include "dualasm/core/termination.h"
#include "dualasm/kinematics/robot_model.h"

namespace dualasm {

struct IkOptions {
  /// Starts tried per target (the seed, table seeds, random restarts): the budget. Work, not
  /// time, so a busy machine gives the same answers; unreachable targets stop after these.
  int max_attempts = 64;
  int max_iterations = 40;           ///< damped least-squares steps per attempt
  double position_tolerance = 1e-6;  ///< m
  double rotation_tolerance = 1e-5;  ///< rad
  std::uint64_t seed = 0;            ///< random restarts are deterministic for a seed
  int table_seeds = 6;               ///< nearest seed-table entries tried before random starts
};

struct IkResult {
  bool ok = false;
  Vector6 q = Vector6::Zero();  ///< rad, inside the limits when ok
  double position_error = 0.0;  ///< m
  double rotation_error = 0.0;  ///< rad
  int attempts = 0;
  int iterations = 0;
  bool stopped = false;  ///< the termination fired before the attempt budget was spent
};

/// Per-thread scratch: KDL solvers hold internal buffers and are not thread safe. The chain is
/// copied too, because KDL::Joint caches its last pose in mutable members.
class IkWorkspace {
 public:
  explicit IkWorkspace(const KDL::Chain& chain);
  IkWorkspace(const IkWorkspace&) = delete;
  IkWorkspace& operator=(const IkWorkspace&) = delete;
  const KDL::Chain chain;
  KDL::ChainFkSolverPos_recursive fk;
  KDL::ChainJntToJacSolver jac;
  KDL::ChainIkSolverPos_LMA lma;
  KDL::JntArray q_kdl, q_out;
  KDL::Jacobian J;
  std::mt19937_64 rng;
};

/// A necessary condition for IK, cheaper than IK (SearchOptions::workspace_test, and every
/// IkSolver::solve): the wrist point (the origin of the arm's last joint link, fixed in the TCP
/// frame) of any reachable TCP pose lies within `radius` of `shoulder` (the first arm joint's
/// origin, fixed in the world), the sum of the link offsets between them: a revolute joint turns
/// its child about the child's own origin, so each offset keeps its length.
struct WristBound {
  Eigen::Vector3d p_tcp_wrist = Eigen::Vector3d::Zero();  ///< wrist point in the TCP frame, m
  Eigen::Vector3d shoulder = Eigen::Vector3d::Zero();     ///< world, m
  double radius = 0.0;  ///< m; infinite if the chain has a prismatic joint or no fixed wrist
  /// Whether a TCP pose may be reachable (false: certainly not).
  bool admits(const Eigen::Isometry3d& T_world_tcp) const {
    return (T_world_tcp * p_tcp_wrist - shoulder).norm() <= radius;
  }
};
/// The wrist bound of `arm` of `model` (joints held as in `model`), with 1 mm of slack for IK
/// tolerances.
WristBound arm_wrist_bound(const RobotModel& model, Arm arm);

/// Immutable after construction: share one solver between threads, one IkWorkspace each. The
/// seed table is the expensive part (~20 ms per 20k entries), so planners that need IK take a
/// solver (or a std::shared_ptr<const IkSolver>) instead of building their own.
class IkSolver {
 public:
  /// `table_size` random configurations inside the limits are stored with their TCP poses
  /// (generated from `table_seed`) and used as starting points for hard targets.
  ///
  /// Seeds (the table and the random restarts of solve()) are drawn from each joint's seed
  /// window: its limits, narrowed to 2π (revolute) or 10 m (prismatic) either side of the point
  /// of the range nearest 0. Ordinary limits lie inside the window and are used as they are;
  /// wider ones (say ±1e6 rad) would add no new revolute poses and spread a prismatic joint's
  /// seeds too thin. Solutions may still use the full limits, e.g. when reached from the caller's
  /// seed. The table's position grid holds at most 2^18 cells (coarser than 5 cm when the TCP
  /// positions spread wider), so its memory never follows the span of the limits.
  /// Throws InputError when a table TCP position is not finite or beyond 1e12 m.
  IkSolver(const RobotModel& model, Arm arm, int table_size = 20000, std::uint64_t table_seed = 1);

  Arm arm() const { return arm_; }
  const RobotModel& model() const { return *model_; }
  std::unique_ptr<IkWorkspace> make_workspace() const;

  /// Joint values (rad) reaching T_base_tcp, or ok=false after options.max_attempts starts.
  /// `q_seed` (may be null) is tried first: nearby solutions are preferred. `termination` is
  /// polled between attempts (one costs ~0.1 ms): when it fires the best attempt so far is
  /// returned with ok=false (and `stopped` set). Without it the answer depends on the seed only.
  IkResult solve(const Eigen::Isometry3d& T_base_tcp, const Vector6* q_seed,
                 const IkOptions& options, IkWorkspace& ws,
                 const Termination& termination = Termination()) const;

  /// Solve every target; target i uses seed options.seed + i, so results do not depend on
  /// `workers` (threads). `times` (s, per target) is filled when non-null. Targets not begun
  /// when `termination` fires are left ok=false with attempts = 0 and `stopped` set.
  std::vector<IkResult> solve_batch(const std::vector<Eigen::Isometry3d>& targets,
                                    const Vector6* q_seed, const IkOptions& options,
                                    int workers = 1, std::vector<double>* times = nullptr,
                                    const Termination& termination = Termination()) const;

  /// One attempt of the damped least-squares iteration from q (rad), no restarts.
  IkResult solve_from(const Eigen::Isometry3d& T_base_tcp, const Vector6& q_start,
                      const IkOptions& options, IkWorkspace& ws) const;

  /// Indices of the seed-table entries nearest to a target (position + 0.1 m/rad orientation).
  std::vector<int> nearest_seeds(const Eigen::Isometry3d& T_base_tcp, int k) const;
  const Vector6& table_q(int i) const { return table_q_[i]; }
  int table_size() const { return static_cast<int>(table_q_.size()); }

  /// Distance from the shoulder beyond which no target is reachable (m), from the table.
  double reach_radius() const { return reach_radius_; }
  const Eigen::Vector3d& shoulder() const { return shoulder_; }

  /// Seed tables built in this process so far (diagnostic: shows whether solvers are shared).
  static long tables_built();

 private:
  void set_seed_window();
  void build_table(int size, std::uint64_t seed);
  Vector6 random_q(std::mt19937_64& rng) const;  ///< uniform in the seed window

  const RobotModel* model_;
  Arm arm_;
  Vector6 lower_, upper_;            ///< the model's joint limits
  Vector6 seed_lower_, seed_upper_;  ///< the seed window inside them (see the constructor)
  std::vector<Vector6> table_q_;
  std::vector<Eigen::Vector3d> table_p_;
  std::vector<Eigen::Quaterniond> table_r_;
  // Seed-table grid over positions: cell -> entry indices.
  double cell_ = 0.05;  ///< m; larger when the positions would need more than 2^18 cells
  Eigen::Vector3d grid_min_ = Eigen::Vector3d::Zero();
  Eigen::Vector3i grid_dim_ = Eigen::Vector3i::Zero();
  std::vector<std::vector<int>> grid_;
  Eigen::Vector3d shoulder_ = Eigen::Vector3d::Zero();
  double reach_radius_ = 0.0;
  WristBound wrist_;  ///< no solution outside it: solve() answers at once
};

}  // namespace dualasm
