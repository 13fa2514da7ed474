#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "dualasm/core/errors.h"
#include "dualasm/planning/time_parameterization.h"

using namespace dualasm;

namespace {

TimeParameterizationOptions limits(Eigen::VectorXd v, Eigen::VectorXd a) {
  TimeParameterizationOptions o;
  o.velocity_limits = std::move(v);
  o.acceleration_limits = std::move(a);
  return o;
}

/// Rest-to-rest time along a straight line of per-joint extents d under the limits: the path
/// fraction λ has speed ≤ V = min v_j/|d_j| and acceleration ≤ A = min a_j/|d_j|.
double bang_bang_time(const Eigen::VectorXd& d, const Eigen::VectorXd& v,
                      const Eigen::VectorXd& a) {
  const double V = (v.array() / d.array().abs()).minCoeff();
  const double A = (a.array() / d.array().abs()).minCoeff();
  if (V * V / A >= 1.0) return 2.0 * std::sqrt(1.0 / A);  // triangular: never reaches V
  return 1.0 / V + V / A;                                 // trapezoidal
}

Eigen::MatrixXd line(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  Eigen::MatrixXd w(2, a.size());
  w.row(0) = a.transpose();
  w.row(1) = b.transpose();
  return w;
}

/// Every sample within the full limits (up to round-off), at rest at both ends, times rising.
void expect_valid(const TimedPath& r, const Eigen::MatrixXd& w,
                  const TimeParameterizationOptions& o) {
  ASSERT_EQ(r.status, Status::Success) << r.message;
  const Eigen::Index M = r.t.size();
  ASSERT_GE(M, 2);
  EXPECT_EQ(r.q.rows(), M);
  EXPECT_EQ(r.qd.rows(), M);
  EXPECT_EQ(r.qdd.rows(), M);
  EXPECT_EQ(r.t[0], 0.0);
  for (Eigen::Index k = 1; k < M; ++k) EXPECT_GT(r.t[k], r.t[k - 1]);
  for (Eigen::Index j = 0; j < w.cols(); ++j) {
    EXPECT_LE(r.qd.col(j).cwiseAbs().maxCoeff(), o.velocity_limits[j] * (1 + 1e-9)) << j;
    EXPECT_LE(r.qdd.col(j).cwiseAbs().maxCoeff(), o.acceleration_limits[j] * (1 + 1e-9)) << j;
  }
  EXPECT_TRUE(r.q.row(0).isApprox(w.row(0)));
  EXPECT_TRUE(r.q.row(M - 1).isApprox(w.row(w.rows() - 1)));
  EXPECT_EQ(r.qd.row(0).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(r.qd.row(M - 1).cwiseAbs().maxCoeff(), 0.0);
}

}  // namespace

TEST(ClampedCubicSpline, ReproducesACubicWithFlatEnds) {
  // 3s² - 2s³ has zero slope at 0 and 1: the clamped spline through its samples is itself.
  Eigen::VectorXd knots(6);
  knots << 0.0, 0.07, 0.3, 0.45, 0.8, 1.0;
  Eigen::MatrixXd values(6, 2);
  for (int k = 0; k < 6; ++k) {
    const double s = knots[k];
    values(k, 0) = 3 * s * s - 2 * s * s * s;
    values(k, 1) = -2.0 * values(k, 0) + 1.0;
  }
  const ClampedCubicSpline spline(knots, values);
  for (double s = 0.0; s <= 1.0; s += 0.01) {
    const double f = 3 * s * s - 2 * s * s * s, df = 6 * s - 6 * s * s, ddf = 6 - 12 * s;
    EXPECT_NEAR(spline.evaluate(s)[0], f, 1e-12);
    EXPECT_NEAR(spline.evaluate(s, 1)[0], df, 1e-11);
    EXPECT_NEAR(spline.evaluate(s, 2)[0], ddf, 1e-10);
    EXPECT_NEAR(spline.evaluate(s, 1)[1], -2.0 * df, 1e-11);
  }
}

TEST(ClampedCubicSpline, InterpolatesIsC2AndFlatAtTheEnds) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  Eigen::VectorXd knots(8);
  Eigen::MatrixXd values(8, 3);
  double s = 0.0;
  for (int k = 0; k < 8; ++k) {
    knots[k] = s;
    s += 0.1 + std::abs(U(rng));
    for (int j = 0; j < 3; ++j) values(k, j) = U(rng);
  }
  const ClampedCubicSpline spline(knots, values);
  for (int k = 0; k < 8; ++k)
    EXPECT_TRUE(spline.evaluate(knots[k]).isApprox(values.row(k).transpose(), 1e-12));
  EXPECT_LT(spline.evaluate(knots[0], 1).norm(), 1e-12);
  EXPECT_LT(spline.evaluate(knots[7], 1).norm(), 1e-12);
  for (int k = 1; k < 7; ++k)
    for (int order = 1; order <= 2; ++order)
      EXPECT_LT((spline.evaluate(knots[k] - 1e-9, order) - spline.evaluate(knots[k] + 1e-9, order))
                    .norm(),
                1e-6)
          << "knot " << k << " order " << order;
}

TEST(ClampedCubicSpline, RejectsBadKnots) {
  Eigen::VectorXd knots(3);
  knots << 0.0, 0.5, 0.5;
  EXPECT_THROW(ClampedCubicSpline(knots, Eigen::MatrixXd::Zero(3, 2)), InputError);
  EXPECT_THROW(ClampedCubicSpline(Eigen::VectorXd::Zero(1), Eigen::MatrixXd::Zero(1, 2)),
               InputError);
  knots << 0.0, 0.5, 1.0;
  EXPECT_THROW(ClampedCubicSpline(knots, Eigen::MatrixXd::Zero(2, 2)), InputError);
}

TEST(TimeParameterization, ChordLengthParameters) {
  Eigen::MatrixXd w(3, 2);
  w << 0, 0, 3, 4, 3, 5;
  const Eigen::VectorXd s = chord_length_parameters(w);
  EXPECT_DOUBLE_EQ(s[0], 0.0);
  EXPECT_DOUBLE_EQ(s[1], 5.0 / 6.0);
  EXPECT_DOUBLE_EQ(s[2], 1.0);
}

// A long 1-D move reaches the velocity limit: trapezoid; a short one does not: triangle.
TEST(TimeParameterization, StraightLineGivesTheBangBangTime) {
  for (double length : {0.2, 3.0}) {
    Eigen::VectorXd a(1), b(1), v(1), acc(1);
    a << 0.1;
    b << 0.1 + length;
    v << 1.0;
    acc << 2.0;
    auto o = limits(v, acc);
    const double expected =
        bang_bang_time(b - a, o.velocity_margin * v, o.acceleration_margin * acc);
    // TOPP-RA's discretisation error is first order in the grid step: about 3 % slower with
    // the default 100 points here, 0.3 % with 1000.
    const TimedPath coarse = time_optimal_trajectory(line(a, b), o);
    EXPECT_GT(coarse.duration(), expected);
    EXPECT_LT(coarse.duration(), 1.05 * expected);
    o.grid_points = 1000;
    const TimedPath r = time_optimal_trajectory(line(a, b), o);
    expect_valid(r, line(a, b), o);
    EXPECT_NEAR(r.duration(), expected, 0.01 * expected) << "length " << length;
    EXPECT_LT(r.duration(), coarse.duration());
    const bool reaches_vmax = r.qd.cwiseAbs().maxCoeff() > 0.97 * v[0];
    EXPECT_EQ(reaches_vmax, length > 1.0) << "length " << length;
  }
}

TEST(TimeParameterization, NDimensionalLineIsSynchronised) {
  Eigen::VectorXd a(4), b(4), v(4), acc(4);
  a << 0.0, 1.0, -0.5, 0.2;
  b << 1.5, 0.2, 0.5, 0.2;  // the last joint does not move
  v << 1.0, 0.5, 2.0, 1.0;
  acc << 3.0, 1.0, 1.0, 1.0;
  auto o = limits(v, acc);
  o.grid_points = 1000;
  const TimedPath r = time_optimal_trajectory(line(a, b), o);
  expect_valid(r, line(a, b), o);
  const double expected = bang_bang_time((b - a).head(3), o.velocity_margin * v.head(3),
                                         o.acceleration_margin * acc.head(3));
  EXPECT_NEAR(r.duration(), expected, 0.01 * expected);
  // Straight line: every sample is on the segment a–b.
  for (Eigen::Index k = 0; k < r.q.rows(); ++k) {
    const Eigen::VectorXd q = r.q.row(k).transpose();
    const double lambda = (q - a).dot(b - a) / (b - a).squaredNorm();
    EXPECT_LT((a + lambda * (b - a) - q).norm(), 1e-9);
    EXPECT_GE(lambda, -1e-12);
    EXPECT_LE(lambda, 1 + 1e-12);
  }
}

TEST(TimeParameterization, CurvedPathStaysOnItsSplineWithinTheLimits) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  Eigen::MatrixXd w(15, 12);
  for (int k = 0; k < w.rows(); ++k)
    for (int j = 0; j < w.cols(); ++j) w(k, j) = (k ? w(k - 1, j) : 0.0) + 0.3 * U(rng);
  auto o = limits(Eigen::VectorXd::Constant(12, 1.5), Eigen::VectorXd::Constant(12, 2.0));
  o.velocity_limits[3] = 0.4;
  const TimedPath r = time_optimal_trajectory(w, o);
  expect_valid(r, w, o);
  EXPECT_EQ(r.grid_points, 300);
  const ClampedCubicSpline spline(chord_length_parameters(w), w);
  for (Eigen::Index k = 1; k + 1 < r.q.rows(); ++k) {
    EXPECT_LT((r.q.row(k).transpose() - spline.evaluate(r.s[k])).norm(), 1e-12);
    if (k > 1) EXPECT_GE(r.s[k], r.s[k - 1]);
  }
  // Sampled every dt unless slowed down.
  EXPECT_NEAR(r.t[1] - r.t[0], o.dt * r.slowdown, 0.02 * o.dt * r.slowdown);
  // Velocities agree with differences of positions.
  for (Eigen::Index k = 1; k + 1 < r.q.rows(); ++k) {
    const Eigen::VectorXd fd =
        (r.q.row(k + 1) - r.q.row(k - 1)).transpose() / (r.t[k + 1] - r.t[k - 1]);
    EXPECT_LT((fd - r.qd.row(k).transpose()).cwiseAbs().maxCoeff(), 0.05) << k;
  }
  const TimedPath again = time_optimal_trajectory(w, o);
  EXPECT_EQ(again.t, r.t);
  EXPECT_EQ(again.q, r.q);
}

TEST(TimeParameterization, SingleWaypointIsOneSampleAtRest) {
  Eigen::MatrixXd w(1, 3);
  w << 0.1, 0.2, 0.3;
  const TimedPath r =
      time_optimal_trajectory(w, limits(Eigen::VectorXd::Ones(3), Eigen::VectorXd::Ones(3)));
  ASSERT_EQ(r.status, Status::Success);
  ASSERT_EQ(r.t.size(), 1);
  EXPECT_EQ(r.q, w);
  EXPECT_EQ(r.qd.norm(), 0.0);
}

TEST(TimeParameterization, BadInputThrows) {
  Eigen::MatrixXd w(3, 2);
  w << 0, 0, 1, 0, 1, 1;
  const auto ok = limits(Eigen::VectorXd::Ones(2), Eigen::VectorXd::Ones(2));
  EXPECT_NO_THROW(time_optimal_trajectory(w, ok));
  auto o = ok;
  o.velocity_limits = Eigen::VectorXd::Ones(3);
  EXPECT_THROW(time_optimal_trajectory(w, o), InputError);
  o = ok;
  o.acceleration_limits[1] = -1.0;
  EXPECT_THROW(time_optimal_trajectory(w, o), InputError);
  o = ok;
  o.velocity_limits[0] = 0.0;
  EXPECT_THROW(time_optimal_trajectory(w, o), InputError);
  o = ok;
  o.dt = 0.0;
  EXPECT_THROW(time_optimal_trajectory(w, o), InputError);
  o = ok;
  o.grid_points = 2;
  EXPECT_THROW(time_optimal_trajectory(w, o), InputError);
  o = ok;
  o.velocity_margin = 1.5;
  EXPECT_THROW(time_optimal_trajectory(w, o), InputError);
  EXPECT_THROW(time_optimal_trajectory(Eigen::MatrixXd(0, 2), ok), InputError);
  Eigen::MatrixXd dup(3, 2);
  dup << 0, 0, 1, 0, 1, 0;
  EXPECT_THROW(time_optimal_trajectory(dup, ok), InputError);
  Eigen::MatrixXd nan = w;
  nan(1, 1) = std::nan("");
  EXPECT_THROW(time_optimal_trajectory(nan, ok), InputError);
  try {
    o = ok;
    o.acceleration_limits[1] = -1.0;
    time_optimal_trajectory(w, o);
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("acceleration_limits[1]"), std::string::npos) << e.what();
  }
}

TEST(RestToRest, TrapezoidTakesTheAnalyticTime) {
  // One joint 1 rad at v = 0.5 rad/s, a = 1 rad/s²: accelerate 0.5 s (0.125 rad), cruise
  // 0.75 rad (1.5 s), brake 0.5 s: 2.5 s. A 0.1 rad move is triangular: 2 sqrt(0.1) s.
  TimeParameterizationOptions o;
  o.velocity_limits = Eigen::Vector2d(0.5, 0.5);
  o.acceleration_limits = Eigen::Vector2d(1.0, 1.0);
  o.dt = 0.001;
  const TimedPath r = rest_to_rest(Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 0), o);
  ASSERT_EQ(r.status, Status::Success);
  EXPECT_TRUE(r.exact);
  EXPECT_NEAR(r.duration(), 2.5, 1e-9);
  EXPECT_EQ(r.q.bottomRows(1), Eigen::RowVector2d(1, 0));
  EXPECT_EQ(r.qd.row(0).norm(), 0.0);
  EXPECT_EQ(r.qd.bottomRows(1).norm(), 0.0);
  EXPECT_LE(r.qd.cwiseAbs().maxCoeff(), 0.5 + 1e-12);
  EXPECT_LE(r.qdd.cwiseAbs().maxCoeff(), 1.0 + 1e-12);
  const TimedPath s = rest_to_rest(Eigen::Vector2d(0, 0), Eigen::Vector2d(0, 0.1), o);
  EXPECT_NEAR(s.duration(), 2 * std::sqrt(0.1), 1e-9);
  EXPECT_EQ(rest_to_rest(Eigen::Vector2d(1, 1), Eigen::Vector2d(1, 1), o).t.size(), 1);
}

/// Valid on the polyline (0,0) → (1,0) → (1,1) only.
class OnTheCorner : public StateValidator {
 public:
  bool is_valid(const Vector12& q) const override {
    const bool first = std::abs(q[1]) < 1e-9 && q[0] >= -1e-9 && q[0] <= 1 + 1e-9;
    const bool second = std::abs(q[0] - 1) < 1e-9 && q[1] >= -1e-9 && q[1] <= 1 + 1e-9;
    return first || second;
  }
};

TEST(TimeParameterize, SplineOffTheCheckedPathFallsBackToTheExactTiming) {
  Eigen::MatrixXd w = Eigen::MatrixXd::Zero(4, kDualDof);
  w(1, 0) = 1;
  w(2, 0) = 1;  // a duplicate, dropped
  w(3, 0) = 1;
  w(3, 1) = 1;
  TimeParameterizationOptions o;
  o.velocity_limits = Eigen::VectorXd::Constant(kDualDof, 1.0);
  o.acceleration_limits = Eigen::VectorXd::Constant(kDualDof, 2.0);
  const TimedPath free = time_parameterize(w, o);
  ASSERT_EQ(free.status, Status::Success);
  EXPECT_FALSE(free.exact);  // the spline cuts the corner
  const OnTheCorner corner;
  SplineCheck check;
  check.validator = &corner;
  const TimedPath exact = time_parameterize(w, o, check);
  ASSERT_EQ(exact.status, Status::Success);
  EXPECT_TRUE(exact.exact);
  for (Eigen::Index k = 0; k < exact.q.rows(); ++k)
    EXPECT_TRUE(corner.is_valid(exact.q.row(k).transpose())) << k;
  // Two exact rest-to-rest pieces of 1 rad each (1 rad/s, 2 rad/s²: 1.5 s each).
  EXPECT_NEAR(exact.duration(), 3.0, 1e-9);
  // It stops at the corner: the middle sample (the pieces have 151 samples each).
  ASSERT_EQ(exact.q.rows(), 301);
  EXPECT_EQ(exact.qd.row(150).norm(), 0.0);
  EXPECT_NEAR(exact.q(150, 0), 1.0, 1e-12);
  EXPECT_NEAR(exact.q(150, 1), 0.0, 1e-12);
  // The deviation bound alone forces it too.
  SplineCheck near;
  near.max_deviation = 1e-6;
  EXPECT_TRUE(time_parameterize(w, o, near).exact);
}
