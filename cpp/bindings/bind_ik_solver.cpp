#include "bind_ik_solver.h"

#include <pybind11/stl.h>

#include <optional>

#include "convert.h"
#include "dualasm/kinematics/ik_solver.h"
#include "dualasm/kinematics/kdl_ik.h"
#include "signal_termination.h"

namespace dualasm::bindings {

namespace {

IkOptions make_options(int max_attempts, std::uint64_t seed, double position_tolerance,
                       double rotation_tolerance) {
  if (max_attempts < 1)
    throw InputError("max_attempts must be ≥ 1, got " + std::to_string(max_attempts));
  if (!(position_tolerance > 0) || !(rotation_tolerance > 0))
    throw InputError("tolerances must be > 0");
  IkOptions o;
  o.max_attempts = max_attempts;
  o.seed = seed;
  o.position_tolerance = position_tolerance;
  o.rotation_tolerance = rotation_tolerance;
  return o;
}

void check_ik(const PyIkSolver* given, const RobotModel& model, Arm arm) {
  if (&given->solver->model() != &model)
    throw InputError(std::string("the ") + to_string(arm) +
                     " IK solver was built for another RobotModel than the planner's");
  if (given->solver->arm() != arm)
    throw InputError(std::string("expected a ") + to_string(arm) + " arm IK solver, got the " +
                     to_string(given->solver->arm()) + " arm's");
}

}  // namespace

std::shared_ptr<const IkSolver> make_shared_ik(std::shared_ptr<RobotModel> model, Arm arm,
                                               int table_size, std::uint64_t table_seed) {
  if (!model) throw InputError("model is None");
  const auto* solver = new IkSolver(*model, arm, table_size, table_seed);
  return std::shared_ptr<const IkSolver>(solver, [model](const IkSolver* s) { delete s; });
}

PyIkSolver::PyIkSolver(std::shared_ptr<RobotModel> m, Arm arm, int table_size,
                       std::uint64_t table_seed)
    : model(std::move(m)),
      solver(make_shared_ik(model, arm, table_size, table_seed)),
      ws(solver->make_workspace()) {}

std::array<std::shared_ptr<const IkSolver>, 2> ik_pair(const std::shared_ptr<RobotModel>& model,
                                                       const OptionalIk& right,
                                                       const OptionalIk& left, int table_size) {
  if (!model) throw InputError("model is None");
  std::array<std::shared_ptr<const IkSolver>, 2> out;
  const auto solver_of = [](const OptionalIk& o) -> const PyIkSolver* {
    if (o.is_none()) return nullptr;
    if (!py::isinstance<PyIkSolver>(o))
      throw InputError("ik_right / ik_left must be IkSolver or None, got " +
                       py::str(py::type::of(o)).cast<std::string>());
    return o.cast<const PyIkSolver*>();
  };
  const PyIkSolver* given[2] = {solver_of(right), solver_of(left)};
  for (Arm arm : {Arm::Right, Arm::Left}) {
    const int a = arm_index(arm);
    if (given[a]) {
      check_ik(given[a], *model, arm);
      out[a] = given[a]->solver;
    } else {
      py::gil_scoped_release release;  // building a seed table takes ~20 ms
      out[a] = make_shared_ik(model, arm, table_size);
    }
  }
  return out;
}

void bind_ik_solver(py::module_& m) {
  const IkOptions d;
  py::class_<PyIkSolver>(
      m, "IkSolver",
      "Inverse kinematics for one arm: damped least squares on KDL's FK and Jacobian, started\n"
      "from q_seed, then from the nearest entries of a seed table of random configurations,\n"
      "then from random restarts inside the limits (KDL LMA as a fallback): max_attempts starts\n"
      "per target, so answers depend on the seed, not on the machine's load.")
      .def(py::init([](std::shared_ptr<RobotModel> model, const std::string& arm, int table_size,
                       std::uint64_t table_seed) {
             return new PyIkSolver(std::move(model), arm_from_string(arm), table_size, table_seed);
           }),
           py::arg("model"), py::arg("arm"), py::kw_only(), py::arg("table_size") = 20000,
           py::arg("table_seed") = 1,
           "Build the solver for 'right' or 'left' with a seed table of table_size entries.")
      .def_property_readonly("arm", [](const PyIkSolver& s) { return to_string(s.solver->arm()); })
      .def_property_readonly(
          "reach_radius", [](const PyIkSolver& s) { return s.solver->reach_radius(); },
          "Distance (m) from the shoulder beyond which no pose is reachable.")
      .def_property_readonly(
          "shoulder", [](const PyIkSolver& s) { return Eigen::Vector3d(s.solver->shoulder()); },
          "Position (3,) in the world frame of the arm's first joint (m).")
      .def(
          "solve",
          [](PyIkSolver& s, const py::handle& T, const py::handle& q_seed,
             const std::optional<Termination>& termination, int max_attempts, std::uint64_t seed,
             double position_tolerance, double rotation_tolerance) -> py::object {
            const IkOptions o =
                make_options(max_attempts, seed, position_tolerance, rotation_tolerance);
            const Eigen::Isometry3d target = to_pose(T, "T_world_tcp");
            Vector6 q0;
            if (!q_seed.is_none()) q0 = to_q6(q_seed, *s.model, s.solver->arm(), "q_seed");
            // The GIL stays held (s.ws is shared): a single solve is short, and Ctrl-C is
            // still polled between attempts.
            SignalTermination guard(termination);
            const IkResult r =
                s.solver->solve(target, q_seed.is_none() ? nullptr : &q0, o, *s.ws, guard.get());
            guard.rethrow();
            if (!r.ok) return py::none();
            return py::cast(Eigen::VectorXd(r.q));
          },
          py::arg("T_world_tcp"), py::kw_only(), py::arg("q_seed") = py::none(),
          py::arg("termination") = py::none(), py::arg("max_attempts") = d.max_attempts,
          py::arg("seed") = d.seed, py::arg("position_tolerance") = d.position_tolerance,
          py::arg("rotation_tolerance") = d.rotation_tolerance,
          "Joint values (6,) in rad reaching T_world_tcp (4,4), or None if none was found in\n"
          "max_attempts starts (or before `termination` fired: a cap on time, and cancel).\n"
          "Deterministic for a seed whenever the termination does not fire.")
      .def(
          "solve_batch",
          [](const PyIkSolver& s, const py::handle& T, const py::handle& q_seed,
             const std::optional<Termination>& termination, int max_attempts, std::uint64_t seed,
             double position_tolerance, double rotation_tolerance, int workers) {
            const IkOptions o =
                make_options(max_attempts, seed, position_tolerance, rotation_tolerance);
            if (workers < 1)
              throw InputError("workers must be ≥ 1, got " + std::to_string(workers));
            const auto targets = to_poses(T, "T_world_tcp");
            Vector6 q0;
            if (!q_seed.is_none()) q0 = to_q6(q_seed, *s.model, s.solver->arm(), "q_seed");
            std::vector<IkResult> results;
            std::vector<double> times;
            SignalTermination guard(termination);
            {
              py::gil_scoped_release release;
              results = s.solver->solve_batch(targets, q_seed.is_none() ? nullptr : &q0, o, workers,
                                              &times, guard.get());
            }
            guard.rethrow();
            const auto n = static_cast<py::ssize_t>(results.size());
            py::array_t<double> Q({n, py::ssize_t(6)});
            py::array_t<bool> ok(n);
            py::array_t<double> t(n);
            py::array_t<int> attempts(n);
            for (py::ssize_t i = 0; i < n; ++i) {
              for (int j = 0; j < 6; ++j)
                Q.mutable_at(i, j) = results[i].ok ? results[i].q[j] : std::nan("");
              ok.mutable_at(i) = results[i].ok;
              t.mutable_at(i) = times[i];
              attempts.mutable_at(i) = results[i].attempts;
            }
            return py::make_tuple(Q, ok, t, attempts);
          },
          py::arg("T_world_tcp"), py::kw_only(), py::arg("q_seed") = py::none(),
          py::arg("termination") = py::none(), py::arg("max_attempts") = d.max_attempts,
          py::arg("seed") = d.seed, py::arg("position_tolerance") = d.position_tolerance,
          py::arg("rotation_tolerance") = d.rotation_tolerance, py::arg("workers") = 1,
          "Solve (N,4,4) targets without the GIL, max_attempts starts each. Returns (Q (N,6)\n"
          "rad, NaN where failed, ok (N,), seconds per target (N,), attempts (N,)). Target i\n"
          "uses seed + i, so the answer does not depend on workers or load. When `termination`\n"
          "fires (time cap, cancel, Ctrl-C) the targets not yet solved come back failed.")
      .def(
          "solve_from",
          [](PyIkSolver& s, const py::handle& T, const py::handle& q_start) -> py::object {
            const IkResult r = s.solver->solve_from(
                to_pose(T, "T_world_tcp"), to_q6(q_start, *s.model, s.solver->arm(), "q_start"),
                IkOptions{}, *s.ws);
            if (!r.ok) return py::none();
            return py::cast(Eigen::VectorXd(r.q));
          },
          py::arg("T_world_tcp"), py::arg("q_start"),
          "One damped least-squares attempt from q_start (6,) rad, no restarts: (6,) or None.");

  m.def("ik_seed_tables_built", &IkSolver::tables_built,
        "IK seed tables built in this process so far (diagnostic: planners built from a Robot\n"
        "share its solvers' tables instead of building their own).");

  m.def(
      "kdl_ik_batch",
      [](std::shared_ptr<RobotModel> model, const std::string& arm, const py::handle& T,
         const py::handle& q_seed, const std::string& method, double position_tolerance,
         double rotation_tolerance) {
        const Arm a = arm_from_string(arm);
        if (method != "nr_jl" && method != "lma")
          throw InputError("method must be \"nr_jl\" or \"lma\", got \"" + method + "\"");
        const auto targets = to_poses(T, "T_world_tcp");
        const Vector6 q0 = to_q6(q_seed, *model, a, "q_seed");
        IkOptions o;
        o.position_tolerance = position_tolerance;
        o.rotation_tolerance = rotation_tolerance;
        std::vector<double> times;
        std::vector<IkResult> results;
        {
          py::gil_scoped_release release;
          results =
              kdl_ik_batch(*model, a, targets, q0,
                           method == "nr_jl" ? KdlIkMethod::NrJl : KdlIkMethod::Lma, o, &times);
        }
        const auto n = static_cast<py::ssize_t>(results.size());
        py::array_t<double> Q({n, py::ssize_t(6)});
        py::array_t<bool> ok(n);
        py::array_t<double> t(n);
        for (py::ssize_t i = 0; i < n; ++i) {
          for (int j = 0; j < 6; ++j) Q.mutable_at(i, j) = results[i].q[j];
          ok.mutable_at(i) = results[i].ok;
          t.mutable_at(i) = times[i];
        }
        return py::make_tuple(Q, ok, t);
      },
      py::arg("model"), py::arg("arm"), py::arg("T_world_tcp"), py::arg("q_seed"), py::kw_only(),
      py::arg("method") = "nr_jl", py::arg("position_tolerance") = 1e-5,
      py::arg("rotation_tolerance") = 1e-4,
      "Baseline: KDL's NR_JL or LMA solver, one attempt per (N,4,4) target from q_seed (6,).\n"
      "Returns (Q (N,6), ok (N,) within tolerance and limits, seconds per target (N,)).");
}

}  // namespace dualasm::bindings
