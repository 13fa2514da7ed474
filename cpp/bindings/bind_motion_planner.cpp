// Python bindings of the planning area: validators, the 12-D motion planner, straight lines.
#include <pybind11/functional.h>
#include <pybind11/stl.h>

#include <chrono>
#include <memory>
#include <mutex>
#include <optional>

#include "bind_ik_solver.h"
#include "bind_planning.h"
#include "convert.h"
#include "dualasm/kinematics/ik_solver.h"
#include "dualasm/planning/joint_path.h"
#include "dualasm/planning/motion_planner.h"
#include "dualasm/planning/scene_validator.h"
#include "dualasm/planning/state_validator.h"
#include "dualasm/planning/straight_line.h"

namespace dualasm::bindings {

namespace {

/// Keeps the validator alive as long as the planner.
struct PyMotionPlanner {
  std::shared_ptr<StateValidator> validator;
  std::unique_ptr<MotionPlanner> planner;
};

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

void bind_motion_planner(py::module_& m) {
  py::class_<StateValidator, std::shared_ptr<StateValidator>>(
      m, "StateValidator",
      "Validity of a configuration q12 = [RARM_JOINT0..5, LARM_JOINT0..5] (rad), e.g.\n"
      "collision-free with held parts attached. Thread safe by contract.")
      .def(
          "is_valid",
          [](const StateValidator& v, const py::handle& q) { return v.is_valid(to_v12(q, "q")); },
          py::arg("q"), "Whether q (12,) rad is valid.")
      .def(
          "is_valid_batch",
          [](const StateValidator& v, const py::handle& Q) {
            const JointPath qs = to_path(Q, "Q");
            py::array_t<bool> out(static_cast<py::ssize_t>(qs.size()));
            auto o = out.mutable_unchecked<1>();
            std::vector<char> ok(qs.size());
            {
              py::gil_scoped_release release;
              for (std::size_t i = 0; i < qs.size(); ++i) ok[i] = v.is_valid(qs[i]);
            }
            for (std::size_t i = 0; i < qs.size(); ++i) o(i) = ok[i] != 0;
            return out;
          },
          py::arg("Q"), "Validity (N,) bool of the configurations Q (N, 12) rad.")
      .def(
          "describe_collision",
          [](const StateValidator& v, const py::handle& q) {
            return pairs_list(v.describe_collision(to_v12(q, "q")));
          },
          py::arg("q"), "The colliding pairs [(a, b), ...] at q (12,) rad; [] when none/unknown.")
      .def(
          "check_path",
          [](const StateValidator& v, const py::handle& path, double resolution) {
            check_resolution(resolution, "resolution");
            const JointPath p = to_path(path, "path");
            PathCheck c;
            {
              py::gil_scoped_release release;
              c = check_path(v, p, resolution);
            }
            py::dict d;
            d["valid"] = c.valid;
            d["segment"] = c.segment;
            d["fraction"] = c.fraction;
            d["q"] = Eigen::VectorXd(c.q);
            d["checks"] = c.checks;
            return d;
          },
          py::arg("path"), py::arg("resolution"),
          "Dense sweep of a path (N, 12) rad: every waypoint and the states at steps of at most\n"
          "`resolution` rad per joint between them. Returns {valid, segment, fraction, q, "
          "checks}.");

  py::class_<CallbackValidator, StateValidator, std::shared_ptr<CallbackValidator>>(
      m, "CallbackValidator",
      "A StateValidator calling Python: is_valid(q (12,)) -> bool and optionally\n"
      "describe(q) -> [(a, b), ...]. Takes the GIL per call (slow; tests and baselines).")
      .def(py::init<py::function, py::object>(), py::arg("is_valid"), py::kw_only(),
           py::arg("describe") = py::none(),
           "Wrap Python callables; an exception they raise is re-raised by the planner call.");

  py::class_<SceneValidator, StateValidator, std::shared_ptr<SceneValidator>>(
      m, "SceneValidator",
      "The collision scene's full-state check as a StateValidator: CollisionScene.is_valid(q,\n"
      "held), minus the `allowed` pairs (contacts intended during one motion).")
      .def(py::init([](const CollisionScene& scene, const py::object& held,
                       const std::vector<CollisionPair>& allowed) {
             HeldParts h = held.is_none() ? HeldParts{} : held.cast<HeldParts>();
             return std::make_shared<SceneValidator>(scene, std::move(h), allowed);
           }),
           py::arg("scene"), py::arg("held") = py::none(), py::kw_only(),
           py::arg("allowed") = std::vector<CollisionPair>{}, py::keep_alive<1, 2>(),
           "Validator over a CollisionScene (kept alive) with HeldParts `held` (None: nothing\n"
           "held, hands open) and `allowed` [(a, b), ...] body pairs ignored.")
      .def_property_readonly(
          "allowed", [](const SceneValidator& v) { return pairs_list(v.allowed()); },
          "Body pairs ignored by this validator.");

  py::class_<MotionPlanResult>(m, "MotionPlanResult",
                               "One 12-D motion query: status, paths (rad) and timings (s).")
      .def_readonly("status", &MotionPlanResult::status, "dualasm.Status.")
      .def_readonly("message", &MotionPlanResult::message, "Why, for anything but success.")
      .def_property_readonly(
          "colliding_pairs",
          [](const MotionPlanResult& r) { return pairs_list(r.colliding_pairs); },
          "[(a, b), ...] for invalid_start / invalid_goal.")
      .def_property_readonly(
          "raw_path", [](const MotionPlanResult& r) { return from_path(r.raw_path); },
          "The planner's waypoints (N, 12) rad.")
      .def_property_readonly(
          "path", [](const MotionPlanResult& r) { return from_path(r.path); },
          "Simplified waypoints (M, 12) rad; empty unless solved. Linear in joint space between.")
      .def_readonly("raw_length", &MotionPlanResult::raw_length, "rad (12-D Euclidean).")
      .def_readonly("length", &MotionPlanResult::length, "rad (12-D Euclidean), ≤ raw_length.")
      .def_readonly("planning_time", &MotionPlanResult::planning_time, "s, to the first solution.")
      .def_readonly("simplification_time", &MotionPlanResult::simplification_time, "s.")
      .def_readonly("total_time", &MotionPlanResult::total_time, "s, everything.")
      .def_readonly("simplification_cut_short", &MotionPlanResult::simplification_cut_short,
                    "Whether the termination ended simplification early.")
      .def_readonly("validity_checks", &MotionPlanResult::validity_checks,
                    "Calls to the validator.")
      .def_property_readonly(
          "solved", [](const MotionPlanResult& r) { return r.status == Status::Success; },
          "status == Status.success.")
      .def("__repr__", [](const MotionPlanResult& r) {
        return "MotionPlanResult(" + std::string(to_string(r.status)) + ", " +
               std::to_string(r.path.size()) + " waypoints, length " + std::to_string(r.length) +
               " rad, " + std::to_string(r.total_time) + " s)";
      });

  const MotionPlannerOptions d;
  py::class_<PyMotionPlanner>(
      m, "MotionPlanner",
      "12-D dual-arm motion planner over OMPL (RealVectorStateSpace(12), bounds from the\n"
      "URDF limits): rrt (the paper: goal bias 0.3), rrtconnect, bitrrt,\n"
      "rrtstar, prm; 500 random shortcuts; dense re-check of the returned path.")
      .def(py::init([](const std::shared_ptr<RobotModel>& model,
                       std::shared_ptr<StateValidator> validator) {
             if (!validator) throw InputError("validator must not be None");
             auto p = std::make_unique<MotionPlanner>(*model, *validator);
             return new PyMotionPlanner{std::move(validator), std::move(p)};
           }),
           py::arg("model"), py::arg("validator"),
           "Planner with the model's joint limits as bounds; keeps the validator alive.")
      .def(py::init([](const py::handle& lower, const py::handle& upper,
                       std::shared_ptr<StateValidator> validator) {
             if (!validator) throw InputError("validator must not be None");
             auto p = std::make_unique<MotionPlanner>(to_v12(lower, "lower"),
                                                      to_v12(upper, "upper"), *validator);
             return new PyMotionPlanner{std::move(validator), std::move(p)};
           }),
           py::arg("lower"), py::arg("upper"), py::arg("validator"),
           "Planner with explicit bounds lower, upper (12,) rad.")
      .def_property_readonly(
          "lower", [](const PyMotionPlanner& p) { return Eigen::VectorXd(p.planner->lower()); },
          "Lower bounds (12,) rad.")
      .def_property_readonly(
          "upper", [](const PyMotionPlanner& p) { return Eigen::VectorXd(p.planner->upper()); },
          "Upper bounds (12,) rad.")
      .def_property_readonly(
          "validator", [](const PyMotionPlanner& p) { return p.validator; }, "The validator.")
      .def(
          "plan",
          [](const PyMotionPlanner& p, const py::handle& q_start, const py::handle& q_goal,
             const std::string& planner, const std::optional<Termination>& termination,
             std::uint64_t seed, double range, double goal_bias, double resolution,
             int shortcut_attempts, double shortcut_range_ratio, bool reduce_vertices, bool smooth,
             int smooth_steps, long max_iterations) {
            MotionPlannerOptions o;
            o.planner = planner_from_string(planner);
            o.seed = seed;
            o.range = range;
            o.goal_bias = goal_bias;
            o.resolution = resolution;
            o.shortcut_attempts = shortcut_attempts;
            o.shortcut_range_ratio = shortcut_range_ratio;
            o.reduce_vertices = reduce_vertices;
            o.smooth = smooth;
            o.smooth_steps = smooth_steps;
            o.max_iterations = max_iterations;
            const Vector12 start = to_v12(q_start, "q_start"), goal = to_v12(q_goal, "q_goal");
            return guarded(
                {p.validator.get()}, termination, kDefaultMotionBudget,
                [&](const Termination& t) { return p.planner->plan(start, goal, o, t); });
          },
          py::arg("q_start"), py::arg("q_goal"), py::kw_only(), py::arg("planner") = "rrt",
          py::arg("termination") = py::none(), py::arg("seed") = d.seed, py::arg("range") = d.range,
          py::arg("goal_bias") = d.goal_bias, py::arg("resolution") = d.resolution,
          py::arg("shortcut_attempts") = d.shortcut_attempts,
          py::arg("shortcut_range_ratio") = d.shortcut_range_ratio,
          py::arg("reduce_vertices") = d.reduce_vertices, py::arg("smooth") = d.smooth,
          py::arg("smooth_steps") = d.smooth_steps, py::arg("max_iterations") = d.max_iterations,
          "Plan from q_start to q_goal (12,) rad before `termination` fires (planning,\n"
          "simplification and the final check; None: Termination(5.0)), GIL released. range (rad, "
          "0 = OMPL's choice, 20 % of the space's\n"
          "extent); resolution = largest joint step (rad) between checked states;\n"
          "same seed -> the same path. Ctrl-C raises KeyboardInterrupt promptly.")
      .def(
          "simplify",
          [](const PyMotionPlanner& p, const py::handle& path,
             const std::optional<Termination>& termination, std::uint64_t seed, double resolution,
             int shortcut_attempts, double shortcut_range_ratio, bool reduce_vertices,
             bool smooth) {
            MotionPlannerOptions o;
            o.seed = seed;
            o.resolution = resolution;
            o.shortcut_attempts = shortcut_attempts;
            o.shortcut_range_ratio = shortcut_range_ratio;
            o.reduce_vertices = reduce_vertices;
            o.smooth = smooth;
            const JointPath in = to_path(path, "path");
            return from_path(
                guarded({p.validator.get()}, termination, 1.0,
                        [&](const Termination& t) { return p.planner->simplify(in, o, t); }));
          },
          py::arg("path"), py::kw_only(), py::arg("termination") = py::none(),
          py::arg("seed") = d.seed, py::arg("resolution") = d.resolution,
          py::arg("shortcut_attempts") = d.shortcut_attempts,
          py::arg("shortcut_range_ratio") = d.shortcut_range_ratio,
          py::arg("reduce_vertices") = d.reduce_vertices, py::arg("smooth") = d.smooth,
          "Shortcut (and optionally reduce / smooth) a valid path (N, 12) rad until `termination`\n"
          "fires (None: Termination(1.0)); never longer.");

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

  m.def(
      "path_length", [](const py::handle& path) { return path_length(to_path(path, "path")); },
      py::arg("path"), "Sum of the 12-D segment lengths (rad) of a path (N, 12).");
  m.def(
      "densify_path",
      [](const py::handle& path, double resolution) {
        check_resolution(resolution, "resolution");
        return from_path(densify(to_path(path, "path"), resolution));
      },
      py::arg("path"), py::arg("resolution"),
      "The path (N, 12) with states inserted so no joint moves more than resolution rad.");

  bind_assembly_motion(m);
}

}  // namespace dualasm::bindings
