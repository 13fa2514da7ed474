#include "dualasm/kinematics/ik_solver.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include "dualasm/core/errors.h"
#include "dualasm/core/parallel.h"
#include "kdl_convert.h"

namespace dualasm {
namespace {

using detail::to_eigen;
using detail::to_kdl;

using Clock = std::chrono::steady_clock;

constexpr double kOrientationWeight = 0.1;  // m per rad when ranking seed-table entries
constexpr double kMaxStep = 0.4;            // rad; keeps Gauss-Newton steps in its basin
constexpr double kDamping = 1e-6;           // squared damping of the least-squares step
// Seed sampling window (see IkSolver in ik_solver.h): a joint's seeds lie within this distance
// of the point of its range nearest 0. Revolute: one full turn each side (FK is 2π-periodic,
// so wider limits add no new poses). Prismatic: 10 m each side.
constexpr double kRevoluteSeedHalfWindow = 2 * M_PI;  // rad
constexpr double kPrismaticSeedHalfWindow = 10.0;     // m
// The seed-table grid never has more cells than this; its cells grow beyond 5 cm when the
// table's TCP positions spread wider (~6 MB of empty cell vectors at most).
constexpr double kMaxGridCells = 1 << 18;

/// Pose error [position (m); rotation vector (rad)] in the base frame.
Vector6 pose_error(const Eigen::Isometry3d& target, const Eigen::Isometry3d& current) {
  Vector6 e;
  e.head<3>() = target.translation() - current.translation();
  const Eigen::AngleAxisd aa(target.linear() * current.linear().transpose());
  e.tail<3>() = aa.angle() * aa.axis();
  return e;
}

/// Moves each angle by ±2π where that brings it inside [lo, hi]. Angles that are not finite or
/// more than 64 turns outside are left alone (the caller rejects them): the loops stay short.
Vector6 wrap_into(const Vector6& q, const Vector6& lo, const Vector6& hi) {
  Vector6 w = q;
  for (int i = 0; i < kArmDof; ++i) {
    if (!(std::abs(w[i] - std::min(std::max(w[i], lo[i]), hi[i])) <= 128 * M_PI)) continue;
    while (w[i] > hi[i] && w[i] - 2 * M_PI >= lo[i]) w[i] -= 2 * M_PI;
    while (w[i] < lo[i] && w[i] + 2 * M_PI <= hi[i]) w[i] += 2 * M_PI;
  }
  return w;
}

Eigen::Matrix<double, 6, 1> unit_weights() { return Eigen::Matrix<double, 6, 1>::Ones(); }

std::atomic<long> g_tables_built{0};

}  // namespace

IkWorkspace::IkWorkspace(const KDL::Chain& source_chain)
    : chain(source_chain),
      fk(chain),
      jac(chain),
      // Unit weights: KDL's default scales orientation by 0.01 and leaves ~1e-3 rad of error.
      lma(chain, unit_weights(), 1e-12, 60, 1e-15),
      q_kdl(chain.getNrOfJoints()),
      q_out(chain.getNrOfJoints()),
      J(chain.getNrOfJoints()) {}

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

IkSolver::IkSolver(const RobotModel& model, Arm arm, int table_size, std::uint64_t table_seed)
    : model_(&model), arm_(arm), lower_(model.lower_limits(arm)), upper_(model.upper_limits(arm)) {
  if (model.chain(arm).getNrOfJoints() != kArmDof)
    throw InputError("IK needs a 6-joint chain, the model's has " +
                     std::to_string(model.chain(arm).getNrOfJoints()));
  if (table_size < 1)
    throw InputError("IK seed table_size must be ≥ 1, got " + std::to_string(table_size));
  for (int k = 0; k < kArmDof; ++k) {
    if (!(std::isfinite(lower_[k]) && std::isfinite(upper_[k]) && lower_[k] <= upper_[k] &&
          std::isfinite(upper_[k] - lower_[k]))) {
      std::ostringstream msg;
      msg << "IK: joint \"" << model.joint_names(arm)[k] << "\" of " << model.source()
          << " has unusable limits [" << lower_[k] << ", " << upper_[k] << "]";
      throw InputError(msg.str());
    }
  }
  set_seed_window();
  build_table(table_size, table_seed);
  wrist_ = arm_wrist_bound(model, arm);
}

void IkSolver::set_seed_window() {
  seed_lower_ = lower_;
  seed_upper_ = upper_;
  for (const LinkInfo& l : model_->links()) {
    const int k = l.q_index - arm_offset(arm_);
    if (l.q_index < 0 || k < 0 || k >= kArmDof) continue;
    const double half =
        l.joint_type == JointType::Prismatic ? kPrismaticSeedHalfWindow : kRevoluteSeedHalfWindow;
    const double centre = std::min(std::max(0.0, lower_[k]), upper_[k]);
    // Exactly the limits when they lie inside the window, so ordinary models are unaffected.
    if (lower_[k] < centre - half) seed_lower_[k] = centre - half;
    if (upper_[k] > centre + half) seed_upper_[k] = centre + half;
  }
}

std::unique_ptr<IkWorkspace> IkSolver::make_workspace() const {
  return std::make_unique<IkWorkspace>(model_->chain(arm_));
}

Vector6 IkSolver::random_q(std::mt19937_64& rng) const {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Vector6 q;
  for (int i = 0; i < kArmDof; ++i)
    q[i] = seed_lower_[i] + u(rng) * (seed_upper_[i] - seed_lower_[i]);
  return q.cwiseMax(seed_lower_).cwiseMin(seed_upper_);  // rounding never leaves the window
}

long IkSolver::tables_built() { return g_tables_built.load(); }

void IkSolver::build_table(int size, std::uint64_t seed) {
  g_tables_built.fetch_add(1, std::memory_order_relaxed);
  std::mt19937_64 rng(seed);
  auto ws = make_workspace();
  table_q_.resize(size);
  table_p_.resize(size);
  table_r_.resize(size);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
  for (int i = 0; i < size; ++i) {
    table_q_[i] = random_q(rng);
    ws->q_kdl.data = table_q_[i];
    KDL::Frame F;
    ws->fk.JntToCart(ws->q_kdl, F);
    const Eigen::Isometry3d T = to_eigen(F);
    table_p_[i] = T.translation();
    table_r_[i] = Eigen::Quaterniond(T.linear());
    if (!table_p_[i].allFinite() || !(table_p_[i].cwiseAbs().maxCoeff() < 1e12)) {
      std::ostringstream msg;
      msg << "IK seed table of the " << to_string(arm_) << " arm of " << model_->source()
          << ": the TCP position at q = [" << table_q_[i].transpose() << "] is ["
          << table_p_[i].transpose() << "] m; check the URDF's joint origins and limits";
      throw InputError(msg.str());
    }
    lo = lo.cwiseMin(table_p_[i]);
    hi = hi.cwiseMax(table_p_[i]);
  }
  // Cells per axis: one empty cell below the lowest entry and at least one above the highest.
  const Eigen::Array3d extent = (hi - lo).array();
  const auto dims = [&](double cell) { return ((extent / cell) + 1.0).floor() + 2.0; };
  if (!(dims(cell_).prod() <= kMaxGridCells)) {
    cell_ = std::max(cell_, extent.maxCoeff() / (std::cbrt(kMaxGridCells) - 3.0));
    while (!(dims(cell_).prod() <= kMaxGridCells)) cell_ *= 1.25;
  }
  grid_min_ = lo.array() - cell_;
  grid_dim_ = dims(cell_).cast<int>();
  grid_.assign(static_cast<std::size_t>(grid_dim_.prod()), {});
  for (int i = 0; i < size; ++i) {
    const Eigen::Vector3i c = ((table_p_[i] - grid_min_) / cell_)
                                  .array()
                                  .floor()
                                  .min(grid_dim_.cast<double>().array() - 1.0)
                                  .cast<int>();
    grid_[(c.z() * grid_dim_.y() + c.y()) * grid_dim_.x() + c.x()].push_back(i);
  }
  // The first arm joint's origin is fixed relative to the base (held joints only above it).
  Vector12 q12 = Vector12::Zero();
  for (std::size_t l = 0; l < model_->links().size(); ++l) {
    if (model_->links()[l].q_index == arm_offset(arm_)) {
      shoulder_ = model_->link_pose(model_->links()[l].name, q12).translation();
      break;
    }
  }
  double r = 0.0;
  for (const auto& p : table_p_) r = std::max(r, (p - shoulder_).norm());
  reach_radius_ = r + 0.05;  // random samples miss the extreme reach; keep a margin
}

std::vector<int> IkSolver::nearest_seeds(const Eigen::Isometry3d& T, int k) const {
  std::vector<int> candidates;
  const Eigen::Vector3d p = T.translation();
  const Eigen::Array3d cell = ((p - grid_min_) / cell_).array().floor();
  if (!cell.allFinite()) return {};
  // Far targets: clamp before converting, so the ring loops below stay within int.
  const Eigen::Vector3i c = cell.max(-8.0).min(grid_dim_.cast<double>().array() + 8.0).cast<int>();
  const int want = std::max(4 * k, 16);
  for (int ring = 1; ring <= 6 && static_cast<int>(candidates.size()) < want; ++ring) {
    candidates.clear();
    for (int z = c.z() - ring; z <= c.z() + ring; ++z)
      for (int y = c.y() - ring; y <= c.y() + ring; ++y)
        for (int x = c.x() - ring; x <= c.x() + ring; ++x) {
          if (x < 0 || y < 0 || z < 0 || x >= grid_dim_.x() || y >= grid_dim_.y() ||
              z >= grid_dim_.z())
            continue;
          const auto& cell = grid_[(z * grid_dim_.y() + y) * grid_dim_.x() + x];
          candidates.insert(candidates.end(), cell.begin(), cell.end());
        }
  }
  if (candidates.empty()) return {};
  const Eigen::Quaterniond qt(T.linear());
  std::vector<std::pair<double, int>> scored;
  scored.reserve(candidates.size());
  for (int i : candidates) {
    const double angle = 2.0 * std::acos(std::min(1.0, std::abs(qt.dot(table_r_[i]))));
    scored.emplace_back((table_p_[i] - p).norm() + kOrientationWeight * angle, i);
  }
  const int n = std::min<int>(k, static_cast<int>(scored.size()));
  std::partial_sort(scored.begin(), scored.begin() + n, scored.end());
  std::vector<int> out(n);
  for (int i = 0; i < n; ++i) out[i] = scored[i].second;
  return out;
}

IkResult IkSolver::solve_from(const Eigen::Isometry3d& target, const Vector6& q_start,
                              const IkOptions& o, IkWorkspace& ws) const {
  IkResult r;
  r.attempts = 1;
  Vector6 q = q_start.cwiseMax(lower_).cwiseMin(upper_);
  double stall_reference = 1e9;
  for (int it = 0; it <= o.max_iterations; ++it) {
    ws.q_kdl.data = q;
    KDL::Frame F;
    ws.fk.JntToCart(ws.q_kdl, F);
    const Vector6 e = pose_error(target, to_eigen(F));
    r.position_error = e.head<3>().norm();
    r.rotation_error = e.tail<3>().norm();
    r.iterations = it;
    if (r.position_error <= o.position_tolerance && r.rotation_error <= o.rotation_tolerance) {
      r.ok = true;
      r.q = q;
      return r;
    }
    // Give up early when the error stops shrinking (a joint limit or a local minimum).
    if (it % 8 == 7) {
      if (e.norm() > 0.5 * stall_reference) break;
      stall_reference = e.norm();
    }
    ws.jac.JntToJac(ws.q_kdl, ws.J);
    const Eigen::Matrix<double, 6, 6> J = ws.J.data;
    const Eigen::Matrix<double, 6, 6> A =
        J * J.transpose() + kDamping * Eigen::Matrix<double, 6, 6>::Identity();
    Vector6 dq = J.transpose() * A.ldlt().solve(e);
    const double m = dq.cwiseAbs().maxCoeff();
    if (m > kMaxStep) dq *= kMaxStep / m;
    q = (q + dq).cwiseMax(lower_).cwiseMin(upper_);
  }
  r.q = q;
  return r;
}

IkResult IkSolver::solve(const Eigen::Isometry3d& target, const Vector6* q_seed, const IkOptions& o,
                         IkWorkspace& ws, const Termination& termination) const {
  ws.rng.seed(o.seed);
  IkResult best;
  int attempts = 0, iterations = 0;
  bool stopped = false;
  const auto finish = [&](IkResult r) {
    r.attempts = attempts;
    r.iterations = iterations;
    r.stopped = stopped;
    return r;
  };
  // Polled before each attempt only, so a termination that never fires leaves the answer to
  // the seed and the attempt budget alone.
  const auto may_start = [&] {
    if (attempts >= o.max_attempts) return false;
    stopped = termination.should_stop();
    return !stopped;
  };
  const auto try_from = [&](const Vector6& q0) {
    IkResult r = solve_from(target, q0, o, ws);
    ++attempts;
    iterations += r.iterations;
    if (!best.ok && (attempts == 1 || r.position_error < best.position_error)) best = r;
    return r;
  };
  if (q_seed && may_start()) {
    IkResult r = try_from(*q_seed);
    if (r.ok) return finish(r);
  }
  // Targets far beyond the reach radius fail at once instead of spending the budget.
  if ((target.translation() - shoulder_).norm() > reach_radius_) return finish(best);
  if (!wrist_.admits(target)) return finish(best);  // exact: no solution is lost
  for (int i : nearest_seeds(target, o.table_seeds)) {
    if (!may_start()) return finish(best);
    IkResult r = try_from(table_q_[i]);
    if (r.ok) return finish(r);
  }
  while (may_start()) {
    Vector6 q0 = random_q(ws.rng);
    if (attempts % 8 == 7) {
      // KDL's LMA ignores limits: wrap its answer into them and polish with our iteration.
      ws.q_kdl.data = q0;
      ws.lma.CartToJnt(ws.q_kdl, to_kdl(target), ws.q_out);
      const Vector6 wrapped = wrap_into(ws.q_out.data, lower_, upper_);
      if (model_->within_limits(arm_, wrapped)) q0 = wrapped;
    }
    IkResult r = try_from(q0);
    if (r.ok) return finish(r);
  }
  return finish(best);
}

std::vector<IkResult> IkSolver::solve_batch(const std::vector<Eigen::Isometry3d>& targets,
                                            const Vector6* q_seed, const IkOptions& o, int workers,
                                            std::vector<double>* times,
                                            const Termination& termination) const {
  const int n = static_cast<int>(targets.size());
  std::vector<IkResult> out(n);
  if (times) times->assign(n, 0.0);
  workers = std::max(1, std::min(workers, n));
  const auto run = [&](int w) {
    auto ws = make_workspace();
    IkOptions oi = o;
    for (int i = w; i < n; i += workers) {
      if (termination.should_stop()) {
        out[i].stopped = true;  // not begun
        continue;
      }
      oi.seed = o.seed + static_cast<std::uint64_t>(i);
      const auto t0 = Clock::now();
      out[i] = solve(targets[i], q_seed, oi, *ws, termination);
      if (times) (*times)[i] = std::chrono::duration<double>(Clock::now() - t0).count();
    }
  };
  for_each_worker(workers, run);
  return out;
}

}  // namespace dualasm
