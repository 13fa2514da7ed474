// Python bindings of the time parameterisation: the clamped cubic spline and TOPP-RA timing.
#include <limits>

#include "bind_planning.h"
#include "convert.h"
#include "dualasm/planning/time_parameterization.h"

namespace dualasm::bindings {

namespace {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

const char* kWaypointsHint = ": N waypoints of n joints in rad";

Eigen::VectorXd per_joint(const py::handle& h, Eigen::Index n, const std::string& what,
                          const char* unit) {
  return to_vector(h, n, what, std::string(": one limit per joint in ") + unit);
}

/// Spline values at one parameter (n,) or at several (M,) -> (M, n).
py::object evaluate(const ClampedCubicSpline& spline, const py::handle& s, int order) {
  if (order < 0 || order > 2)
    throw InputError("order must be 0, 1 or 2, got " + std::to_string(order));
  Array a = Array::ensure(s);
  if (!a || a.ndim() > 1) throw InputError("s must be a number or a (M,) array");
  if (a.ndim() == 0) return py::cast(spline.evaluate(*a.data(), order));
  RowMatrix out(a.shape(0), spline.dof());
  for (py::ssize_t k = 0; k < a.shape(0); ++k)
    out.row(k) = spline.evaluate(a.data()[k], order).transpose();
  return py::cast(out);
}

}  // namespace

void bind_time_parameterization(py::module_& m) {
  py::class_<ClampedCubicSpline>(
      m, "ClampedCubicSpline",
      "Interpolating cubic spline with zero first derivative at both ends (scipy's\n"
      "CubicSpline(bc_type='clamped')); the path TOPP-RA times.")
      .def(py::init([](const py::handle& knots, const py::handle& values) {
             const Eigen::MatrixXd v = to_rows(values, "values", ": N values of n joints");
             return ClampedCubicSpline(to_vector(knots, v.rows(), "knots", ": one per value"), v);
           }),
           py::arg("knots"), py::arg("values"),
           "Spline through values (N, n) at strictly increasing knots (N,), N ≥ 2.")
      .def("__call__", &evaluate, py::arg("s"), py::arg("order") = 0,
           "Value (order 0) or derivative (1, 2) w.r.t. s at s (a number: (n,); (M,): (M, n));\n"
           "s is clamped to the knots.")
      .def_property_readonly("dof", &ClampedCubicSpline::dof, "n, values per knot.")
      .def_property_readonly("knots", &ClampedCubicSpline::knots, "The knots (N,).");

  m.def(
      "chord_length_parameters",
      [](const py::handle& waypoints) {
        return chord_length_parameters(to_rows(waypoints, "waypoints", kWaypointsHint));
      },
      py::arg("waypoints"),
      "Cumulative chord length of waypoints (N, n) divided by the total: (N,) from 0 to 1.\n"
      "Coinciding consecutive waypoints (≤ 1e-12 rad apart) raise InputError.");

  py::class_<TimedPath>(m, "TimedPath",
                        "A path timed from rest to rest, sampled every dt (times slowdown).")
      .def_readonly("status", &TimedPath::status, "dualasm.Status: success or infeasible.")
      .def_readonly("message", &TimedPath::message, "Why, when infeasible.")
      .def_readonly("t", &TimedPath::t, "Sample times (M,) s, from 0.")
      .def_readonly("s", &TimedPath::s, "Spline parameter (M,) at the samples, 0..1.")
      .def_property_readonly(
          "q", [](const TimedPath& r) { return RowMatrix(r.q); }, "Positions (M, n) rad.")
      .def_property_readonly(
          "qd", [](const TimedPath& r) { return RowMatrix(r.qd); }, "Velocities (M, n) rad/s.")
      .def_property_readonly(
          "qdd", [](const TimedPath& r) { return RowMatrix(r.qdd); },
          "Accelerations (M, n) rad/s².")
      .def_readonly("slowdown", &TimedPath::slowdown,
                    "≥ 1: uniform slow-down applied so every sample is within the limits.")
      .def_readonly("grid_points", &TimedPath::grid_points, "TOPP-RA grid size used.")
      .def_readonly("exact", &TimedPath::exact,
                    "Timed along the waypoint polyline, stopping at each waypoint.")
      .def_property_readonly("duration", &TimedPath::duration, "s, the last sample time.")
      .def_property_readonly(
          "solved", [](const TimedPath& r) { return r.status == Status::Success; },
          "status == Status.success.")
      .def("__repr__", [](const TimedPath& r) {
        return "TimedPath(" + std::string(to_string(r.status)) + ", " + std::to_string(r.t.size()) +
               " samples, " + std::to_string(r.duration()) + " s)";
      });

  const TimeParameterizationOptions d;
  m.def(
      "time_optimal_trajectory",
      [](const py::handle& waypoints, const py::handle& velocity_limits,
         const py::handle& acceleration_limits, double dt, int grid_points, double velocity_margin,
         double acceleration_margin) {
        TimeParameterizationOptions o;
        const Eigen::MatrixXd w = to_rows(waypoints, "waypoints", kWaypointsHint);
        o.velocity_limits = per_joint(velocity_limits, w.cols(), "velocity_limits", "rad/s");
        o.acceleration_limits =
            per_joint(acceleration_limits, w.cols(), "acceleration_limits", "rad/s²");
        o.dt = dt;
        o.grid_points = grid_points;
        o.velocity_margin = velocity_margin;
        o.acceleration_margin = acceleration_margin;
        py::gil_scoped_release release;
        return time_optimal_trajectory(w, o);
      },
      py::arg("waypoints"), py::arg("velocity_limits"), py::arg("acceleration_limits"),
      py::kw_only(), py::arg("dt") = d.dt, py::arg("grid_points") = d.grid_points,
      py::arg("velocity_margin") = d.velocity_margin,
      py::arg("acceleration_margin") = d.acceleration_margin,
      "Time-optimal timing (TOPP-RA) of the clamped cubic spline through waypoints (N, n) rad\n"
      "(chord-length parameter), from rest to rest, within velocity_limits (n,) rad/s and\n"
      "acceleration_limits (n,) rad/s², sampled every dt s. grid_points: TOPP-RA grid on s\n"
      "(0: min(2000, max(100, 20 N))); TOPP-RA is given margin × the limits, and the samples\n"
      "never exceed the full limits (else the timing is slowed uniformly, see slowdown).\n"
      "Coinciding consecutive waypoints raise InputError. GIL released.");

  m.def(
      "time_parameterize",
      [](const py::handle& waypoints, const py::handle& velocity_limits,
         const py::handle& acceleration_limits, double dt,
         const std::shared_ptr<StateValidator>& validator, double resolution,
         double max_deviation) {
        TimeParameterizationOptions o;
        const Eigen::MatrixXd w = to_rows(waypoints, "waypoints", kWaypointsHint);
        o.velocity_limits = per_joint(velocity_limits, w.cols(), "velocity_limits", "rad/s");
        o.acceleration_limits =
            per_joint(acceleration_limits, w.cols(), "acceleration_limits", "rad/s²");
        o.dt = dt;
        SplineCheck check;
        check.validator = validator.get();
        check.resolution = resolution;
        check.max_deviation = max_deviation;
        // No budget of its own: the termination only carries a failing callback's stop.
        return guarded({validator.get()}, Termination(), 0.0,
                       [&](const Termination&) { return time_parameterize(w, o, check); });
      },
      py::arg("waypoints"), py::arg("velocity_limits"), py::arg("acceleration_limits"),
      py::kw_only(), py::arg("dt") = d.dt, py::arg("validator") = nullptr,
      py::arg("resolution") = 0.02,
      py::arg("max_deviation") = std::numeric_limits<double>::infinity(),
      "The timing of a planned path (N, n) rad from rest to rest within the limits: the\n"
      "time-optimal spline timing when every sample (densified at resolution rad) is valid for\n"
      "`validator` (None: no check) and within max_deviation rad of the polyline, else the\n"
      "exact timing stopping at each waypoint (exact = True). Duplicate waypoints are dropped.\n"
      "GIL released.");
}

}  // namespace dualasm::bindings
