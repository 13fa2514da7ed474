#include "dualasm/planning/time_parameterization.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <vector>

#include "dualasm/core/errors.h"
#include "dualasm/planning/joint_path.h"

namespace dualasm {

// --------------------------------------------------------------------------- spline

ClampedCubicSpline::ClampedCubicSpline(const Eigen::VectorXd& knots, const Eigen::MatrixXd& values)
    : knots_(knots), values_(values) {
  const Eigen::Index N = knots.size();
  if (N < 2 || values.rows() != N || values.cols() < 1) {
    std::ostringstream m;
    m << "spline: values have shape (" << values.rows() << ", " << values.cols() << ") for " << N
      << " knots, expected (" << N << ", n ≥ 1) with at least 2 knots";
    throw InputError(m.str());
  }
  if (!knots.allFinite() || !values.allFinite())
    throw InputError("spline: knots and values must be finite");
  const Eigen::VectorXd h = knots.tail(N - 1) - knots.head(N - 1);
  if (!(h.array() > 0).all()) throw InputError("spline: knots must be strictly increasing");

  const Eigen::Index n = values.cols();
  Eigen::MatrixXd delta(N - 1, n);  // secant slopes of the intervals
  for (Eigen::Index k = 0; k + 1 < N; ++k)
    delta.row(k) = (values.row(k + 1) - values.row(k)) / h[k];

  // Slopes m_k with m_0 = m_{N-1} = 0 (clamped); C² continuity at the interior knots gives
  // h_k m_{k-1} + 2 (h_{k-1} + h_k) m_k + h_{k-1} m_{k+1} = 3 (h_k δ_{k-1} + h_{k-1} δ_k),
  // a diagonally dominant tridiagonal system: Thomas' algorithm, all joints at once.
  slopes_ = Eigen::MatrixXd::Zero(N, n);
  const Eigen::Index interior = N - 2;
  if (interior > 0) {
    Eigen::VectorXd diag(interior), upper(interior);
    Eigen::MatrixXd rhs(interior, n);
    for (Eigen::Index r = 0; r < interior; ++r) {
      const Eigen::Index k = r + 1;
      diag[r] = 2.0 * (h[k - 1] + h[k]);
      upper[r] = h[k - 1];  // coefficient of m_{k+1}
      rhs.row(r) = 3.0 * (h[k] * delta.row(k - 1) + h[k - 1] * delta.row(k));
    }
    for (Eigen::Index r = 1; r < interior; ++r) {
      const double lower = h[r + 1];  // coefficient of m_{k-1} in row r (k = r + 1)
      const double w = lower / diag[r - 1];
      diag[r] -= w * upper[r - 1];
      rhs.row(r) -= w * rhs.row(r - 1);
    }
    slopes_.row(interior) = rhs.row(interior - 1) / diag[interior - 1];
    for (Eigen::Index r = interior - 2; r >= 0; --r)
      slopes_.row(r + 1) = (rhs.row(r) - upper[r] * slopes_.row(r + 2)) / diag[r];
  }

  c2_.resize(N - 1, n);
  c3_.resize(N - 1, n);
  for (Eigen::Index k = 0; k + 1 < N; ++k) {
    const auto m0 = slopes_.row(k), m1 = slopes_.row(k + 1), d = delta.row(k);
    c2_.row(k) = (3.0 * d - 2.0 * m0 - m1) / h[k];
    c3_.row(k) = (m0 + m1 - 2.0 * d) / (h[k] * h[k]);
  }
}

int ClampedCubicSpline::interval(double s) const {
  const double* begin = knots_.data();
  const double* end = begin + knots_.size();
  const auto k = std::upper_bound(begin, end, s) - begin - 1;
  return static_cast<int>(std::clamp<std::ptrdiff_t>(k, 0, knots_.size() - 2));
}

void ClampedCubicSpline::evaluate(double s, Eigen::Ref<Eigen::VectorXd> q,
                                  Eigen::Ref<Eigen::VectorXd> dq,
                                  Eigen::Ref<Eigen::VectorXd> ddq) const {
  s = std::clamp(s, knots_[0], knots_[knots_.size() - 1]);
  const int k = interval(s);
  const double x = s - knots_[k];
  const auto c1 = slopes_.row(k).transpose();
  const auto c2 = c2_.row(k).transpose();
  const auto c3 = c3_.row(k).transpose();
  q = values_.row(k).transpose() + x * (c1 + x * (c2 + x * c3));
  dq = c1 + x * (2.0 * c2 + 3.0 * x * c3);
  ddq = 2.0 * c2 + 6.0 * x * c3;
}

Eigen::VectorXd ClampedCubicSpline::evaluate(double s, int order) const {
  if (order < 0 || order > 2)
    throw InputError("spline: derivative order must be 0, 1 or 2, got " + std::to_string(order));
  Eigen::VectorXd q(dof()), dq(dof()), ddq(dof());
  evaluate(s, q, dq, ddq);
  return order == 0 ? q : order == 1 ? dq : ddq;
}

Eigen::VectorXd chord_length_parameters(const Eigen::MatrixXd& waypoints) {
  const Eigen::Index N = waypoints.rows();
  Eigen::VectorXd s = Eigen::VectorXd::Zero(N);
  for (Eigen::Index k = 1; k < N; ++k) {
    const double step = (waypoints.row(k) - waypoints.row(k - 1)).norm();
    if (!(step > 1e-12)) {
      std::ostringstream m;
      m << "waypoints " << k - 1 << " and " << k << " coincide (distance " << step
        << " rad ≤ 1e-12): remove consecutive duplicates first";
      throw InputError(m.str());
    }
    s[k] = s[k - 1] + step;
  }
  if (N > 1) s /= s[N - 1];
  return s;
}

// --------------------------------------------------------------------------- TOPP-RA
namespace {

// Squared path speeds x = ṡ² above this are treated as unbounded (s is normalised to [0, 1]);
// keeps the arithmetic finite where the path's tangent vanishes.
constexpr double kXCap = 1e12;
constexpr double kRelTol = 1e-9;

struct Interval {
  double lo = 0.0, hi = 0.0;
};

/// The linear constraints of one stage on (u, x) = (s̈, ṡ²), each a·u + b·x ≤ g, sorted by the
/// sign of a and divided by |a|: upper bounds u ≤ c0 - c1 x, lower bounds u ≥ c1 x - c0, and
/// rows without u, b x ≤ g.
struct StageRows {
  struct Bound {
    double c0, c1;
  };
  struct XRow {
    double b, g;
  };
  std::vector<Bound> upper, lower;
  std::vector<XRow> x_only;
  double a_eps = 0.0;  ///< |a| at or below this counts as 0 (q' ≈ 0)

  void clear() {
    upper.clear();
    lower.clear();
    x_only.clear();
  }
  void add(double a, double b, double g) {
    if (a > a_eps)
      upper.push_back({g / a, b / a});
    else if (a < -a_eps)
      lower.push_back({g / -a, b / -a});
    else
      x_only.push_back({b, g});
  }
};

/// The spline's derivatives on the TOPP-RA grid, and the limits with their margins.
struct Problem {
  int stages = 0;  ///< N; grid points s_0..s_N
  double delta = 0.0;
  Eigen::MatrixXd dq, ddq;  ///< (N+1, n)
  Eigen::VectorXd vmax, amax;
  double a_eps = 0.0;
};

/// Constraints of stage i given the controllable set `next` at i+1: velocity and acceleration
/// at s_i, acceleration at s_{i+1} with x_{i+1} = x + 2Δu (toppra's "interpolation"
/// discretisation), x ≥ 0 and x + 2Δu ∈ next.
void stage_rows(const Problem& p, int i, Interval next, StageRows& rows) {
  rows.clear();
  rows.a_eps = p.a_eps;
  const double d2 = 2.0 * p.delta;
  double xmax = kXCap;
  for (Eigen::Index j = 0; j < p.dq.cols(); ++j) {
    const double a0 = p.dq(i, j), b0 = p.ddq(i, j);
    const double a1 = p.dq(i + 1, j) + d2 * p.ddq(i + 1, j), b1 = p.ddq(i + 1, j);
    const double amax = p.amax[j];
    rows.add(a0, b0, amax);
    rows.add(-a0, -b0, amax);
    rows.add(a1, b1, amax);
    rows.add(-a1, -b1, amax);
    if (a0 != 0.0) xmax = std::min(xmax, p.vmax[j] * p.vmax[j] / (a0 * a0));
  }
  rows.add(0.0, 1.0, xmax);
  rows.add(0.0, -1.0, 0.0);
  rows.add(d2, 1.0, next.hi);
  rows.add(-d2, -1.0, -next.lo);
}

/// Narrows [lo, hi] by b x ≤ g; `scale` sizes the round-off allowed when b ≈ 0.
bool apply(double b, double g, double b_scale, double g_scale, Interval& x) {
  if (std::abs(b) <= 1e-12 * b_scale) return g >= -kRelTol * (g_scale + 1e-300);
  if (b > 0)
    x.hi = std::min(x.hi, g / b);
  else
    x.lo = std::max(x.lo, g / b);
  return true;
}

/// The x for which some u satisfies every row: Fourier–Motzkin elimination of u, exact for
/// two variables (every lower bound on u paired with every upper bound). False if empty.
bool feasible_x(const StageRows& rows, Interval& x) {
  x = {0.0, kXCap};
  for (const auto& r : rows.x_only)
    if (!apply(r.b, r.g, std::abs(r.b), std::abs(r.g), x)) return false;
  for (const auto& up : rows.upper)
    for (const auto& low : rows.lower)
      if (!apply(up.c1 + low.c1, up.c0 + low.c0, std::abs(up.c1) + std::abs(low.c1),
                 std::abs(up.c0) + std::abs(low.c0), x))
        return false;
  if (x.lo > x.hi) {
    if (x.lo - x.hi > kRelTol * std::max(1.0, x.hi)) return false;
    x.lo = x.hi;  // empty by round-off only
  }
  return true;
}

/// The largest u the rows allow at x.
double largest_u(const StageRows& rows, double x) {
  double u = std::numeric_limits<double>::infinity();
  for (const auto& up : rows.upper) u = std::min(u, up.c0 - up.c1 * x);
  return u;
}

std::string at_grid(const Problem& p, int i) {
  std::ostringstream m;
  m << "s = " << i * p.delta << " (grid point " << i << " of " << p.stages + 1 << ")";
  return m.str();
}

/// Backward pass: controllable sets K_N = {0}, K_i from K_{i+1}. Empty message on success.
std::string controllable_sets(const Problem& p, std::vector<Interval>& K) {
  K.assign(p.stages + 1, Interval{});
  StageRows rows;
  for (int i = p.stages - 1; i >= 0; --i) {
    stage_rows(p, i, K[i + 1], rows);
    if (!feasible_x(rows, K[i]))
      return "no controllable path speed at " + at_grid(p, i) + " (numerical failure)";
  }
  if (K[0].lo > kRelTol * std::max(1.0, K[0].hi))
    return "the path cannot start at rest: 0 is not in the controllable set at s = 0";
  return {};
}

/// Forward pass from rest: the greatest admissible s̈ at each stage, kept controllable.
Eigen::VectorXd greedy_speeds(const Problem& p, const std::vector<Interval>& K) {
  Eigen::VectorXd x = Eigen::VectorXd::Zero(p.stages + 1);
  StageRows rows;
  for (int i = 0; i < p.stages; ++i) {
    stage_rows(p, i, K[i + 1], rows);
    const double next = x[i] + 2.0 * p.delta * largest_u(rows, x[i]);
    x[i + 1] = std::clamp(next, std::max(0.0, K[i + 1].lo), K[i + 1].hi);
  }
  return x;
}

void check_limits(const Eigen::VectorXd& v, Eigen::Index n, const char* name, const char* unit) {
  if (v.size() != n) {
    std::ostringstream m;
    m << name << " has " << v.size() << " entries, expected " << n << " (one per joint, " << unit
      << ")";
    throw InputError(m.str());
  }
  for (Eigen::Index j = 0; j < n; ++j)
    if (!(v[j] > 0) || !std::isfinite(v[j])) {
      std::ostringstream m;
      m << name << "[" << j << "] = " << v[j] << ", expected a finite number > 0 " << unit;
      throw InputError(m.str());
    }
}

void check_inputs(const Eigen::MatrixXd& w, const TimeParameterizationOptions& o) {
  if (w.rows() < 1 || w.cols() < 1) {
    std::ostringstream m;
    m << "waypoints have shape (" << w.rows() << ", " << w.cols()
      << "), expected (N, n) rad with N ≥ 1 waypoints of n ≥ 1 joints";
    throw InputError(m.str());
  }
  if (!w.allFinite()) throw InputError("waypoints have non-finite entries (NaN or inf)");
  check_limits(o.velocity_limits, w.cols(), "velocity_limits", "rad/s");
  check_limits(o.acceleration_limits, w.cols(), "acceleration_limits", "rad/s²");
  if (!(o.dt > 0) || !std::isfinite(o.dt))
    throw InputError("dt must be a finite number > 0 s, got " + std::to_string(o.dt));
  if (o.grid_points != 0 && o.grid_points < 3)
    throw InputError("grid_points must be 0 (automatic) or ≥ 3, got " +
                     std::to_string(o.grid_points));
  for (double m : {o.velocity_margin, o.acceleration_margin})
    if (!(m > 0 && m <= 1))
      throw InputError("velocity_margin and acceleration_margin must be in (0, 1], got " +
                       std::to_string(m));
}

Problem make_problem(const ClampedCubicSpline& spline, int grid_points,
                     const TimeParameterizationOptions& o) {
  Problem p;
  p.stages = grid_points - 1;
  p.delta = 1.0 / p.stages;
  const int n = spline.dof();
  p.dq.resize(grid_points, n);
  p.ddq.resize(grid_points, n);
  Eigen::VectorXd q(n), dq(n), ddq(n);
  for (int i = 0; i < grid_points; ++i) {
    spline.evaluate(static_cast<double>(i) / p.stages, q, dq, ddq);
    p.dq.row(i) = dq.transpose();
    p.ddq.row(i) = ddq.transpose();
  }
  p.vmax = o.velocity_margin * o.velocity_limits;
  p.amax = o.acceleration_margin * o.acceleration_limits;
  p.a_eps = 1e-12 * std::max(p.dq.cwiseAbs().maxCoeff(), 1e-300);
  return p;
}

/// The timing with constant s̈ on each stage (toppra's ParametrizeConstAccel).
struct GridTiming {
  Eigen::VectorXd t, sd, u;  ///< (N+1,) s, (N+1,) 1/s, (N,) 1/s²
};

GridTiming grid_timing(const Problem& p, const Eigen::VectorXd& x) {
  GridTiming g;
  g.sd = x.cwiseMax(0.0).cwiseSqrt();
  g.t.resize(p.stages + 1);
  g.u.resize(p.stages);
  g.t[0] = 0.0;
  for (int i = 0; i < p.stages; ++i) {
    g.u[i] = (x[i + 1] - x[i]) / (2.0 * p.delta);
    g.t[i + 1] = g.t[i] + 2.0 * p.delta / (g.sd[i] + g.sd[i + 1]);
  }
  return g;
}

/// Samples the grid timing every dt over [0, T] (at least the two ends).
void sample(const ClampedCubicSpline& spline, const Problem& p, const GridTiming& g, double dt,
            TimedPath& out) {
  const double T = g.t[p.stages];
  const double steps = std::ceil(T / dt);
  if (!(steps < 1e7))
    throw InputError("dt = " + std::to_string(dt) + " s gives over 1e7 samples over " +
                     std::to_string(T) + " s");
  const Eigen::Index M = std::max<Eigen::Index>(2, static_cast<Eigen::Index>(steps) + 1);
  const int n = spline.dof();
  out.t = Eigen::VectorXd::LinSpaced(M, 0.0, T);
  out.s.resize(M);
  out.q.resize(M, n);
  out.qd.resize(M, n);
  out.qdd.resize(M, n);
  Eigen::VectorXd q(n), dq(n), ddq(n);
  int i = 0;
  for (Eigen::Index k = 0; k < M; ++k) {
    while (i + 1 < p.stages && g.t[i + 1] <= out.t[k]) ++i;
    const double tau = std::clamp(out.t[k] - g.t[i], 0.0, g.t[i + 1] - g.t[i]);
    const double s0 = i * p.delta;
    const double s =
        std::clamp(s0 + g.sd[i] * tau + 0.5 * g.u[i] * tau * tau, s0, std::min(1.0, s0 + p.delta));
    const double speed = std::max(0.0, g.sd[i] + g.u[i] * tau);
    spline.evaluate(s, q, dq, ddq);
    out.s[k] = s;
    out.q.row(k) = q.transpose();
    out.qd.row(k) = (dq * speed).transpose();
    out.qdd.row(k) = (ddq * speed * speed + dq * g.u[i]).transpose();
  }
}

/// Slows the whole timing uniformly if a sample exceeds a full limit (between grid points).
void enforce_limits(const TimeParameterizationOptions& o, TimedPath& out) {
  double r = 1.0;
  for (Eigen::Index j = 0; j < out.q.cols(); ++j) {
    r = std::max(r, out.qd.col(j).cwiseAbs().maxCoeff() / o.velocity_limits[j]);
    r = std::max(r, std::sqrt(out.qdd.col(j).cwiseAbs().maxCoeff() / o.acceleration_limits[j]));
  }
  if (r <= 1.0) return;
  out.slowdown = r;
  out.t *= r;
  out.qd /= r;
  out.qdd /= r * r;
}

TimedPath at_rest(const Eigen::MatrixXd& waypoints) {
  TimedPath out;
  out.status = Status::Success;
  out.t = Eigen::VectorXd::Zero(1);
  out.s = Eigen::VectorXd::Zero(1);
  out.q = waypoints.topRows(1);
  out.qd = Eigen::MatrixXd::Zero(1, waypoints.cols());
  out.qdd = out.qd;
  return out;
}

}  // namespace

namespace {

/// The rest-to-rest profile of the straight line a → b: path speed and acceleration limits
/// sv (1/s), sa (1/s²) of s in [0, 1], acceleration time and total time (s); sv infinite
/// when a == b.
struct LineProfile {
  double sv = std::numeric_limits<double>::infinity(), sa = sv, t_acc = 0.0, t_total = 0.0;
};

LineProfile line_profile(const Eigen::VectorXd& d, const TimeParameterizationOptions& o) {
  LineProfile p;
  for (Eigen::Index j = 0; j < d.size(); ++j) {
    if (std::abs(d[j]) == 0) continue;
    p.sv = std::min(p.sv, o.velocity_limits[j] / std::abs(d[j]));
    p.sa = std::min(p.sa, o.acceleration_limits[j] / std::abs(d[j]));
  }
  if (!std::isfinite(p.sv)) return p;
  p.t_acc = p.sv / p.sa;
  if (p.sa * p.t_acc * p.t_acc >= 1.0) {  // triangular: full speed is never reached
    p.t_acc = std::sqrt(1.0 / p.sa);
    p.sv = p.sa * p.t_acc;
    p.t_total = 2 * p.t_acc;
  } else {
    p.t_total = 2 * p.t_acc + (1.0 - p.sa * p.t_acc * p.t_acc) / p.sv;
  }
  return p;
}

std::string stall_message(double seconds) {
  return "the spline's timing stalls (" + std::to_string(seconds) +
         " s, over twice the waypoints' timed at rest: a near-cusp)";
}

/// s: the duration of the waypoints timed exactly, at rest at every waypoint.
double polyline_duration(const Eigen::MatrixXd& w, const TimeParameterizationOptions& o) {
  double t = 0.0;
  for (Eigen::Index i = 0; i + 1 < w.rows(); ++i)
    t += line_profile((w.row(i + 1) - w.row(i)).transpose(), o).t_total;
  return t;
}

}  // namespace

TimedPath time_optimal_trajectory(const Eigen::MatrixXd& waypoints,
                                  const TimeParameterizationOptions& options) {
  check_inputs(waypoints, options);
  if (waypoints.rows() == 1) return at_rest(waypoints);
  const ClampedCubicSpline spline(chord_length_parameters(waypoints), waypoints);
  const auto N = static_cast<int>(waypoints.rows());
  const int grid =
      options.grid_points ? options.grid_points : std::min(2000, std::max(100, 20 * N));
  const Problem p = make_problem(spline, grid, options);

  TimedPath out;
  out.grid_points = grid;
  std::vector<Interval> K;
  out.message = controllable_sets(p, K);
  if (!out.message.empty()) return out;
  const GridTiming timing = grid_timing(p, greedy_speeds(p, K));
  if (!timing.t.allFinite()) {
    out.message = "the path speed vanishes between grid points (numerical failure)";
    return out;
  }
  // Stopping at every waypoint bounds a sound timing: one far slower has nearly stopped
  // between grid points or been slowed down whole (a near-cusp of the spline): a numerical
  // failure, not a motion.
  const double stall = 2.0 * polyline_duration(waypoints, options) + 1.0;
  if (timing.t[p.stages] > stall) {
    out.message = stall_message(timing.t[p.stages]);
    return out;
  }
  sample(spline, p, timing, options.dt, out);
  // Exact end points at rest, as the spline's ends are (up to round-off).
  out.q.row(0) = waypoints.row(0);
  out.q.row(out.q.rows() - 1) = waypoints.row(N - 1);
  out.qd.row(0).setZero();
  out.qd.row(out.qd.rows() - 1).setZero();
  enforce_limits(options, out);
  if (out.duration() > stall) {
    out.message = stall_message(out.duration());
    return out;
  }
  out.status = Status::Success;
  return out;
}

// --------------------------------------------------------------------------- exact timing

TimedPath rest_to_rest(const Eigen::VectorXd& a, const Eigen::VectorXd& b,
                       const TimeParameterizationOptions& o) {
  check_inputs(a.transpose(), o);
  if (b.size() != a.size() || !b.allFinite())
    throw InputError("rest_to_rest: b must be finite with as many joints as a (" +
                     std::to_string(a.size()) + ")");
  const Eigen::VectorXd d = b - a;
  const LineProfile profile = line_profile(d, o);
  if (!std::isfinite(profile.sv)) return at_rest(a.transpose());
  const double sv = profile.sv, sa = profile.sa, t_acc = profile.t_acc;
  const double t_total = profile.t_total;
  const double steps = std::ceil(t_total / o.dt);
  if (!(steps < 1e7))
    throw InputError("dt = " + std::to_string(o.dt) + " s gives over 1e7 samples over " +
                     std::to_string(t_total) + " s");
  const Eigen::Index M = std::max<Eigen::Index>(2, static_cast<Eigen::Index>(steps) + 1);
  TimedPath out;
  out.status = Status::Success;
  out.exact = true;
  out.t = Eigen::VectorXd::LinSpaced(M, 0.0, t_total);
  out.s.resize(M);
  out.q.resize(M, a.size());
  out.qd.resize(M, a.size());
  out.qdd.resize(M, a.size());
  for (Eigen::Index k = 0; k < M; ++k) {
    const double t = out.t[k];
    double s, sd, sdd;
    if (t < t_acc) {
      s = 0.5 * sa * t * t, sd = sa * t, sdd = sa;
    } else if (t > t_total - t_acc) {
      const double tr = t_total - t;
      s = 1.0 - 0.5 * sa * tr * tr, sd = sa * tr, sdd = -sa;
    } else {
      s = 0.5 * sa * t_acc * t_acc + sv * (t - t_acc), sd = sv, sdd = 0.0;
    }
    if (k == M - 1) s = 1.0, sd = 0.0;
    out.s[k] = s;
    out.q.row(k) = (a + s * d).transpose();
    out.qd.row(k) = (sd * d).transpose();
    out.qdd.row(k) = (sdd * d).transpose();
  }
  out.q.row(M - 1) = b.transpose();
  return out;
}

TimedPath concatenate(const std::vector<TimedPath>& parts) {
  TimedPath out;
  out.status = Status::Success;
  if (parts.empty()) return out;
  Eigen::Index M = 0;
  const Eigen::Index n = parts.front().q.cols();
  for (std::size_t k = 0; k < parts.size(); ++k) {
    if (parts[k].t.size() < 1 || parts[k].q.cols() != n)
      throw InputError("concatenate: part " + std::to_string(k) +
                       " is empty or has another number of joints");
    M += parts[k].t.size() - (k > 0 ? 1 : 0);
  }
  out.t.resize(M);
  out.s.resize(M);
  out.q.resize(M, n);
  out.qd.resize(M, n);
  out.qdd.resize(M, n);
  Eigen::Index row = 0;
  double t0 = 0.0;
  for (std::size_t k = 0; k < parts.size(); ++k) {
    const TimedPath& p = parts[k];
    const Eigen::Index skip = k > 0 ? 1 : 0;  // the junction sample is shared (both at rest)
    const Eigen::Index m = p.t.size() - skip;
    out.t.segment(row, m) = p.t.tail(m).array() + t0;
    out.s.segment(row, m) = p.s.tail(m).array() + static_cast<double>(k);
    out.q.middleRows(row, m) = p.q.bottomRows(m);
    out.qd.middleRows(row, m) = p.qd.bottomRows(m);
    out.qdd.middleRows(row, m) = p.qdd.bottomRows(m);
    row += m;
    t0 += p.duration();
    out.slowdown = std::max(out.slowdown, p.slowdown);
    out.exact = out.exact || p.exact;
  }
  return out;
}

namespace {

/// Largest distance (rad) of a sample of q (M, n) from the polyline through waypoints (N, n).
double max_distance_to_polyline(const Eigen::MatrixXd& q, const Eigen::MatrixXd& w) {
  double worst = 0.0;
  for (Eigen::Index k = 0; k < q.rows(); ++k) {
    double best = std::numeric_limits<double>::infinity();
    for (Eigen::Index i = 0; i + 1 < w.rows(); ++i) {
      const Eigen::VectorXd a = w.row(i).transpose(), d = (w.row(i + 1) - w.row(i)).transpose();
      const double len2 = std::max(d.squaredNorm(), 1e-300);
      const double f = std::clamp((q.row(k).transpose() - a).dot(d) / len2, 0.0, 1.0);
      best = std::min(best, (a + f * d - q.row(k).transpose()).norm());
    }
    worst = std::max(worst, best);
  }
  return worst;
}

bool spline_passes(const TimedPath& timed, const Eigen::MatrixXd& w, const SplineCheck& check) {
  if (check.validator) {
    if (timed.q.cols() != kDualDof)
      throw InputError("a validator checks 12-D paths, the waypoints have " +
                       std::to_string(timed.q.cols()) + " joints");
    JointPath samples(static_cast<std::size_t>(timed.q.rows()));
    for (Eigen::Index k = 0; k < timed.q.rows(); ++k) samples[k] = timed.q.row(k).transpose();
    if (!check_path(*check.validator, samples, check.resolution).valid) return false;
  }
  return !(max_distance_to_polyline(timed.q, w) > check.max_deviation);
}

}  // namespace

TimedPath time_parameterize(const Eigen::MatrixXd& waypoints,
                            const TimeParameterizationOptions& options, const SplineCheck& check) {
  check_inputs(waypoints, options);
  if (check.validator) check_resolution(check.resolution, "resolution");
  if (!(check.max_deviation > 0))
    throw InputError("max_deviation must be > 0 rad (infinity: no bound), got " +
                     std::to_string(check.max_deviation));
  // Consecutive duplicates dropped (≤ 1e-12 rad apart): the spline needs distinct waypoints.
  std::vector<Eigen::Index> keep{0};
  for (Eigen::Index i = 1; i < waypoints.rows(); ++i)
    if ((waypoints.row(i) - waypoints.row(keep.back())).norm() > 1e-12) keep.push_back(i);
  Eigen::MatrixXd w(static_cast<Eigen::Index>(keep.size()), waypoints.cols());
  for (std::size_t i = 0; i < keep.size(); ++i) w.row(i) = waypoints.row(keep[i]);
  if (w.rows() == 1) return at_rest(w);
  if (w.rows() == 2) return rest_to_rest(w.row(0).transpose(), w.row(1).transpose(), options);
  TimedPath spline = time_optimal_trajectory(w, options);
  // Stopping at every waypoint is the fallback, so a spline that is slower still is no gain.
  const bool faster = spline.duration() <= polyline_duration(w, options);
  if (spline.status == Status::Success && faster && spline_passes(spline, w, check)) return spline;
  // The spline left the checked path (or TOPP-RA failed): time the polyline exactly.
  std::vector<TimedPath> parts;
  for (Eigen::Index i = 0; i + 1 < w.rows(); ++i)
    parts.push_back(rest_to_rest(w.row(i).transpose(), w.row(i + 1).transpose(), options));
  TimedPath out = concatenate(parts);
  out.grid_points = spline.grid_points;
  out.message = spline.status != Status::Success
                    ? "TOPP-RA found no timing (" + spline.message + "): timed exactly"
                : !faster ? "the spline is slower than the waypoints timed at rest: timed exactly"
                          : "the spline leaves the checked path: timed exactly";
  return out;
}

}  // namespace dualasm
