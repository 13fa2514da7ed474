#pragma once
// Time-optimal timing of a joint path within per-joint velocity and acceleration limits: a
// clamped cubic spline through the waypoints (chord-length parameter s in [0, 1]) timed by
// TOPP-RA (Pham & Pham 2018, reachability analysis) on a uniform grid in s, then sampled every
// dt. Starts and ends at rest. Works for any number of joints (12 for both arms).
#include <Eigen/Core>
#include <string>

#include "dualasm/planning/motion_planner.h"

namespace dualasm {

/// The interpolating cubic spline through values (N, n) at increasing knots (N,) with zero first
/// derivative at both ends (scipy's CubicSpline(bc_type="clamped")). Evaluation outside the
/// knots clamps the parameter to them.
class ClampedCubicSpline {
 public:
  /// Throws InputError unless N ≥ 2, knots are finite and strictly increasing, values finite.
  ClampedCubicSpline(const Eigen::VectorXd& knots, const Eigen::MatrixXd& values);

  /// The value (order 0), first or second derivative (order 1, 2) at parameter s, (n,).
  Eigen::VectorXd evaluate(double s, int order = 0) const;
  /// All three at once: q, dq/ds, d²q/ds².
  void evaluate(double s, Eigen::Ref<Eigen::VectorXd> q, Eigen::Ref<Eigen::VectorXd> dq,
                Eigen::Ref<Eigen::VectorXd> ddq) const;

  int dof() const { return static_cast<int>(values_.cols()); }
  const Eigen::VectorXd& knots() const { return knots_; }

 private:
  int interval(double s) const;
  Eigen::VectorXd knots_;
  Eigen::MatrixXd values_;   ///< (N, n)
  Eigen::MatrixXd c2_, c3_;  ///< (N-1, n): q = v + c1 h + c2 h² + c3 h³ on each interval
  Eigen::MatrixXd slopes_;   ///< (N, n) first derivatives at the knots (c1)
};

/// Chord-length parameters of waypoints (N, n): 0, |w1 - w0|, ... divided by the total, so
/// s runs from 0 to 1. Throws InputError if two consecutive waypoints coincide (≤ 1e-12 rad).
Eigen::VectorXd chord_length_parameters(const Eigen::MatrixXd& waypoints);

struct TimeParameterizationOptions {
  /// rad/s per joint (n,), > 0.
  Eigen::VectorXd velocity_limits;
  /// rad/s² per joint (n,), > 0.
  Eigen::VectorXd acceleration_limits;
  /// TOPP-RA grid points on s in [0, 1]; 0: min(2000, max(100, 20 · waypoints)).
  int grid_points = 0;
  /// s, sampling period of the result.
  double dt = 0.01;
  /// TOPP-RA meets the limits at its grid points only: it is given these fractions of them so
  /// that the samples between grid points stay within the full limits.
  double velocity_margin = 0.98;
  double acceleration_margin = 0.95;
};

/// A timed path sampled every dt (times slowdown) from rest to rest: t (M,) s, path parameter
/// s (M,), q (M, n) rad, qd (M, n) rad/s, qdd (M, n) rad/s².
struct TimedPath {
  PlanStatus status = PlanStatus::Infeasible;  ///< Solved or Infeasible
  std::string message;                         ///< why, when Infeasible
  Eigen::VectorXd t;
  Eigen::VectorXd s;
  Eigen::MatrixXd q, qd, qdd;
  /// ≥ 1: the factor by which the whole timing was slowed because a sample still exceeded a
  /// limit (1 almost always); the sample spacing is slowdown · dt.
  double slowdown = 1.0;
  int grid_points = 0;  ///< TOPP-RA grid size used
  double duration() const { return t.size() ? t[t.size() - 1] : 0.0; }
};

/// The time-optimal timing of the clamped cubic spline through waypoints (N, n) rad (chord
/// length parameter), at rest at both ends, every sample within the full limits. q at the first
/// and last sample are exactly the end waypoints. N = 1 gives one sample at rest. Bad sizes,
/// non-finite values, limits ≤ 0, dt ≤ 0, margins outside (0, 1] and coinciding consecutive
/// waypoints throw InputError; a timing that numerics cannot find returns Infeasible.
TimedPath time_optimal_trajectory(const Eigen::MatrixXd& waypoints,
                                  const TimeParameterizationOptions& options);

}  // namespace dualasm
