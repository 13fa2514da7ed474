#pragma once
// Time-optimal timing of a joint path within per-joint velocity and acceleration limits: a
// clamped cubic spline through the waypoints (chord-length parameter s in [0, 1]) timed by
// TOPP-RA (Pham & Pham 2018, reachability analysis) on a uniform grid in s, then sampled every
// dt. Starts and ends at rest. Works for any number of joints (12 for both arms).
//
// time_parameterize() is what a planned path gets: the spline's timing when the spline stays
// valid (and near the waypoints), else the exact timing of the polyline, stopping at every
// waypoint (rest_to_rest per segment).
#include <Eigen/Core>
#include <limits>
#include <string>
#include <vector>

#include "dualasm/core/status.h"
#include "dualasm/planning/state_validator.h"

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
/// s (M,) (the spline's, 0..1; for an exact timing the waypoint segment's index plus the
/// fraction along it), q (M, n) rad, qd (M, n) rad/s, qdd (M, n) rad/s².
struct TimedPath {
  Status status = Status::Infeasible;  ///< Success or Infeasible
  std::string message;                 ///< why, when Infeasible
  Eigen::VectorXd t;
  Eigen::VectorXd s;
  Eigen::MatrixXd q, qd, qdd;
  /// ≥ 1: the factor by which the whole timing was slowed because a sample still exceeded a
  /// limit (1 almost always); the sample spacing is slowdown · dt.
  double slowdown = 1.0;
  int grid_points = 0;  ///< TOPP-RA grid size used
  bool exact = false;   ///< timed along the waypoint polyline, stopping at each waypoint
  double duration() const { return t.size() ? t[t.size() - 1] : 0.0; }
};

/// The time-optimal timing of the clamped cubic spline through waypoints (N, n) rad (chord
/// length parameter), at rest at both ends, every sample within the full limits. q at the first
/// and last sample are exactly the end waypoints. N = 1 gives one sample at rest. Bad sizes,
/// non-finite values, limits ≤ 0, dt ≤ 0, margins outside (0, 1] and coinciding consecutive
/// waypoints throw InputError; a timing that numerics cannot find returns Infeasible.
TimedPath time_optimal_trajectory(const Eigen::MatrixXd& waypoints,
                                  const TimeParameterizationOptions& options);

/// The exact straight motion a → b (n,), rad, trapezoidal in time (triangular when short), all
/// joints synchronised, at rest at both ends, within the options' full limits (no margins),
/// sampled every ≤ dt. a = b gives one sample at rest.
TimedPath rest_to_rest(const Eigen::VectorXd& a, const Eigen::VectorXd& b,
                       const TimeParameterizationOptions& options);

/// Timings at rest at their junctions, one after the other: each after the first loses its
/// first sample (the previous one's last), times and s run on (s by the part's index).
TimedPath concatenate(const std::vector<TimedPath>& parts);

/// What the spline's timing must pass to be used instead of the exact one.
struct SplineCheck {
  /// Every sample, and the states between them at `resolution`, valid (nullptr: no check).
  const StateValidator* validator = nullptr;
  double resolution = 0.02;  ///< rad
  /// rad, largest 12-D distance of a sample from the waypoint polyline.
  double max_deviation = std::numeric_limits<double>::infinity();
};

/// The timing of a planned path (N, n) rad, at rest at both ends, every sample within the full
/// limits: consecutive duplicate waypoints are dropped; one waypoint gives one sample at rest,
/// two the exact rest_to_rest; more the time-optimal spline timing when it passes `check`, else
/// (or when TOPP-RA fails) the exact timing of each segment, concatenated (`exact`). Bad
/// input throws InputError as time_optimal_trajectory does.
TimedPath time_parameterize(const Eigen::MatrixXd& waypoints,
                            const TimeParameterizationOptions& options,
                            const SplineCheck& check = {});

}  // namespace dualasm
