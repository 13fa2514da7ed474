// Python binding of straight TCP lines for both arms.
#include <pybind11/stl.h>

#include <array>
#include <memory>
#include <optional>

#include "bind_ik_solver.h"
#include "bind_planning.h"
#include "convert.h"
#include "dualasm/kinematics/ik_solver.h"
#include "dualasm/planning/straight_line.h"

namespace dualasm::bindings {

namespace {

/// Two IK solvers on one model (usually a Robot's, shared), for straight lines.
struct PyStraightLinePlanner {
  std::shared_ptr<RobotModel> model;
  std::array<std::shared_ptr<const IkSolver>, 2> ik;  ///< right, left
};

std::array<Eigen::Isometry3d, 2> to_goal_pair(const py::handle& T) {
  const auto poses = to_poses(T, "T_world_tcp_goal");
  if (poses.size() != 2)
    throw InputError("T_world_tcp_goal must hold 2 poses (right, left) with shape (2, 4, 4), got " +
                     std::to_string(poses.size()));
  return {poses[0], poses[1]};
}

}  // namespace

void bind_straight_line(py::module_& m) {
  py::class_<StraightLineResult>(m, "StraightLineResult",
                                 "Straight TCP lines of both arms: status, IK waypoints (rad).")
      .def_readonly("status", &StraightLineResult::status, "dualasm.Status.")
      .def_readonly("message", &StraightLineResult::message, "Why, for anything but success.")
      .def_property_readonly(
          "colliding_pairs",
          [](const StraightLineResult& r) { return pairs_list(r.colliding_pairs); },
          "[(a, b), ...] at the first invalid state.")
      .def_property_readonly(
          "path", [](const StraightLineResult& r) { return from_path(r.path); },
          "IK waypoints (N, 12) rad from q_start to the end of the line.")
      .def_readonly("max_line_error", &StraightLineResult::max_line_error,
                    "m, largest TCP distance from the line at checked states.")
      .def_readonly("time", &StraightLineResult::time, "s.")
      .def_readonly("validity_checks", &StraightLineResult::validity_checks,
                    "Calls to the validator.")
      .def_property_readonly(
          "solved", [](const StraightLineResult& r) { return r.status == Status::Success; },
          "status == Status.success.")
      .def("__repr__", [](const StraightLineResult& r) {
        return "StraightLineResult(" + std::string(to_string(r.status)) + ", " +
               std::to_string(r.path.size()) + " waypoints" +
               (r.message.empty() ? "" : ", " + r.message) + ")";
      });

  const StraightLineOptions ld;
  py::class_<PyStraightLinePlanner>(
      m, "StraightLinePlanner",
      "Straight TCP lines for both arms at once by IK interpolation (each waypoint seeded\n"
      "with the previous solution), joint jumps rejected, collisions checked between.")
      .def(py::init([](std::shared_ptr<RobotModel> model, int table_size,
                       const OptionalIk& ik_right, const OptionalIk& ik_left) {
             auto ik = ik_pair(model, ik_right, ik_left, table_size);
             return new PyStraightLinePlanner{std::move(model), std::move(ik)};
           }),
           py::arg("model"), py::kw_only(), py::arg("table_size") = 20000,
           py::arg("ik_right") = py::none(), py::arg("ik_left") = py::none(),
           "Shares the IkSolvers ik_right / ik_left of this model (no new seed tables), or builds\n"
           "one per arm with seed tables of table_size entries.")
      .def(
          "plan",
          [](const PyStraightLinePlanner& s, const std::shared_ptr<StateValidator>& validator,
             const py::handle& q_start, const py::handle& T_goal, double step, double rotation_step,
             double max_joint_step, double resolution, double line_tolerance,
             const std::optional<Termination>& termination) {
            if (!validator) throw InputError("validator must not be None");
            StraightLineOptions o;
            o.step = step;
            o.rotation_step = rotation_step;
            o.max_joint_step = max_joint_step;
            o.resolution = resolution;
            o.line_tolerance = line_tolerance;
            const Vector12 q0 = to_q12(q_start, *s.model, "q_start");
            const auto goal = to_goal_pair(T_goal);
            return guarded({validator.get()}, termination, 0.0, [&](const Termination& t) {
              return plan_straight_line({s.ik[0].get(), s.ik[1].get()}, *validator, q0, goal, o, t);
            });
          },
          py::arg("validator"), py::arg("q_start"), py::arg("T_world_tcp_goal"), py::kw_only(),
          py::arg("step") = ld.step, py::arg("rotation_step") = ld.rotation_step,
          py::arg("max_joint_step") = ld.max_joint_step, py::arg("resolution") = ld.resolution,
          py::arg("line_tolerance") = ld.line_tolerance, py::arg("termination") = py::none(),
          "Move both TCPs from their poses at q_start (12,) rad to T_world_tcp_goal (2, 4, 4)\n"
          "(right, left; world frame) along straight lines (orientation by slerp). step (m),\n"
          "rotation_step (rad) between IK waypoints; max_joint_step (rad) rejects jumps;\n"
          "resolution (rad) between collision checks; line_tolerance (m). Stops with timeout /\n"
          "cancelled once `termination` fires (None: no budget; Ctrl-C still stops it).");
}

}  // namespace dualasm::bindings
