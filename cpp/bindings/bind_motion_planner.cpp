// Python binding of the 12-D motion planner, and the entry of the planning area's bindings.
#include <pybind11/stl.h>

#include <memory>
#include <optional>

#include "bind_planning.h"
#include "convert.h"
#include "dualasm/planning/motion_planner.h"
#include "dualasm/planning/state_validator.h"

namespace dualasm::bindings {

namespace {

/// Keeps the validator alive as long as the planner.
struct PyMotionPlanner {
  std::shared_ptr<StateValidator> validator;
  std::unique_ptr<MotionPlanner> planner;
};

}  // namespace

/// The planning area: validators first (the planners' signatures name them), then the planners.
void bind_motion_planner(py::module_& m) {
  bind_state_validator(m);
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

  bind_straight_line(m);
  bind_assembly_motion(m);
}

}  // namespace dualasm::bindings
