// Python binding of the assembly motion: the segment sequence of a search solution, timed.
#include <pybind11/stl.h>

#include <memory>
#include <optional>
#include <string>

#include "bind_ik_solver.h"
#include "bind_planning.h"
#include "convert.h"
#include "dualasm/planning/assembly_motion.h"

namespace dualasm::bindings {

namespace {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using OptionalName = std::optional<std::string>;

py::object held_tuple(const std::array<std::string, 2>& held) {
  const auto name = [](const std::string& s) -> py::object {
    if (s.empty()) return py::none();
    return py::str(s);
  };
  return py::make_tuple(name(held[0]), name(held[1]));
}

Eigen::Vector2d to_widths(const py::handle& h, const std::string& what) {
  return to_vector(h, 2, what, ": (right, left) jaw widths in m");
}

using PlaceList = std::vector<std::pair<py::object, std::shared_ptr<StateValidator>>>;

/// The cycle from the binding's arguments; the candidates' validators join `used`.
AssemblyCycle to_cycle(bool release, bool place, bool home, const std::string& insert_arm,
                       const py::handle& T_tcp_product, const PlaceList& candidates,
                       double preplace_height, std::optional<double> release_width,
                       std::vector<const StateValidator*>& used) {
  AssemblyCycle c;
  c.release = release;
  c.place = place;
  c.home = home;
  c.insert_arm = arm_from_string(insert_arm);
  if (!T_tcp_product.is_none()) c.T_tcp_product = to_pose(T_tcp_product, "T_tcp_product");
  c.preplace_height = preplace_height;
  c.release_width = release_width;
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    const std::string where = "place_candidates[" + std::to_string(i) + "]";
    if (!candidates[i].second) throw InputError(where + ": its validator must not be None");
    c.place_candidates.push_back(
        {to_pose(candidates[i].first, where + " T_world_product"), candidates[i].second.get()});
    used.push_back(candidates[i].second.get());
  }
  return c;
}

}  // namespace

void bind_assembly_motion(py::module_& m) {
  py::class_<MotionSegment>(m, "AssemblyMotionSegment",
                            "One segment of an assembly motion: waypoints (rad), its timing from\n"
                            "t = 0 (s) and the jaw widths (m) per sample.")
      .def_property_readonly(
          "name", [](const MotionSegment& s) { return std::string(to_string(s.name)); },
          "'to_pregrasp', 'approach', 'close', 'lift', 'transfer', 'insert', 'release',\n"
          "'retreat' (dualasm.plan.SegmentName values).")
      .def_property_readonly(
          "kind", [](const MotionSegment& s) { return std::string(to_string(s.kind)); },
          "'plan' (12-D plan), 'line' (straight TCP lines) or 'gripper' (jaws only).")
      .def_readonly("status", &MotionSegment::status, "dualasm.Status.")
      .def_readonly("message", &MotionSegment::message, "Why, for anything but success.")
      .def_property_readonly(
          "colliding_pairs", [](const MotionSegment& s) { return pairs_list(s.colliding_pairs); },
          "[(a, b), ...] at the failing state, when named.")
      .def_property_readonly(
          "path", [](const MotionSegment& s) { return from_path(s.path); },
          "Waypoints (N, 12) rad.")
      .def_property_readonly(
          "t", [](const MotionSegment& s) { return s.timing.t; },
          "Sample times (M,) s from 0; empty unless success.")
      .def_property_readonly(
          "q", [](const MotionSegment& s) { return RowMatrix(s.timing.q); },
          "Positions (M, 12) rad.")
      .def_property_readonly(
          "qd", [](const MotionSegment& s) { return RowMatrix(s.timing.qd); },
          "Velocities (M, 12) rad/s.")
      .def_property_readonly(
          "qdd", [](const MotionSegment& s) { return RowMatrix(s.timing.qdd); },
          "Accelerations (M, 12) rad/s².")
      .def_property_readonly(
          "gripper", [](const MotionSegment& s) { return RowMatrix(s.gripper); },
          "Jaw widths (M, 2) m per sample.")
      .def_property_readonly(
          "width", [](const MotionSegment& s) { return Eigen::VectorXd(s.width); },
          "Jaw widths (2,) m during the segment (a gripper segment: at its end).")
      .def_property_readonly(
          "held", [](const MotionSegment& s) { return held_tuple(s.held); },
          "(right, left) part names held (None: nothing).")
      .def_readonly("raw_length", &MotionSegment::raw_length, "rad.")
      .def_readonly("length", &MotionSegment::length, "rad.")
      .def_readonly("planning_time", &MotionSegment::planning_time, "s.");

  py::class_<AssemblyMotionResult>(
      m, "AssemblyMotionResult",
      "The assembly motion: segments in order and the timed ones joined into one trajectory.")
      .def_readonly("status", &AssemblyMotionResult::status,
                    "success when every segment is, else the first failed segment's.")
      .def_property_readonly(
          "failed_segment",
          [](const AssemblyMotionResult& r) {
            return r.failed_segment ? py::object(py::str(to_string(*r.failed_segment)))
                                    : py::object(py::none());
          },
          "Name of the first failed segment, or None.")
      .def_readonly("segments", &AssemblyMotionResult::segments, "[AssemblyMotionSegment].")
      .def_property_readonly(
          "t", [](const AssemblyMotionResult& r) { return r.trajectory.t; },
          "Sample times (M,) s of the joined timed segments.")
      .def_property_readonly(
          "q", [](const AssemblyMotionResult& r) { return RowMatrix(r.trajectory.q); },
          "(M, 12) rad.")
      .def_property_readonly(
          "qd", [](const AssemblyMotionResult& r) { return RowMatrix(r.trajectory.qd); },
          "(M, 12) rad/s.")
      .def_property_readonly(
          "qdd", [](const AssemblyMotionResult& r) { return RowMatrix(r.trajectory.qdd); },
          "(M, 12) rad/s².")
      .def_property_readonly(
          "gripper", [](const AssemblyMotionResult& r) { return RowMatrix(r.gripper); },
          "Jaw widths (M, 2) m.")
      .def_property_readonly(
          "attached",
          [](const AssemblyMotionResult& r) {
            return Eigen::Matrix<bool, Eigen::Dynamic, 2, Eigen::RowMajor>(r.attached);
          },
          "(M, 2) bool: whether the right / left hand holds its part.")
      .def_property_readonly(
          "spans",
          [](const AssemblyMotionResult& r) {
            py::list out;
            for (const SegmentSpan& s : r.spans)
              out.append(py::make_tuple(to_string(s.name), s.first, s.last));
            return out;
          },
          "[(name, first, last)]: the samples of each timed segment (consecutive ones share\n"
          "their boundary sample).")
      .def_property_readonly(
          "place_index",
          [](const AssemblyMotionResult& r) {
            return r.place_index ? py::object(py::int_(*r.place_index)) : py::object(py::none());
          },
          "Index of the place candidate used, or None (no place planned).")
      .def_property_readonly(
          "T_world_product_placed",
          [](const AssemblyMotionResult& r) -> py::object {
            if (!r.place_index) return py::none();
            return from_pose(r.T_world_product_placed);
          },
          "(4, 4) the product where place_down ended (FK, m), or None.")
      .def_readonly("planning_time", &AssemblyMotionResult::planning_time, "s, the whole call.");

  const AssemblyMotionOptions d;
  const StraightLineOptions ld;
  m.def(
      "plan_assembly_motion",
      [](std::shared_ptr<RobotModel> model, const OptionalIk& ik_right, const OptionalIk& ik_left,
         const std::map<std::string, std::shared_ptr<StateValidator>>& validators,
         const py::handle& q_home, const py::handle& q_pregrasp, const py::handle& q_grasp,
         const py::handle& q_preassembly, const py::handle& q_assembly,
         const std::pair<OptionalName, OptionalName>& parts, const py::handle& gripper_open,
         const py::handle& gripper_closed, const py::handle& q_lift,
         const std::optional<Termination>& termination, const std::string& planner,
         std::uint64_t seed, double range, double goal_bias, int shortcut_attempts,
         double segment_time_budget, double resolution, double velocity_scale,
         const py::handle& acceleration_limits, double dt, double gripper_time, double line_step,
         double lift_height, bool release, double retreat_distance, bool cycle_release,
         bool cycle_place, bool cycle_home, const std::string& insert_arm,
         const py::handle& T_tcp_product, const PlaceList& place_candidates, double preplace_height,
         std::optional<double> release_width, double clearance, int workers) {
        const auto ik = ik_pair(model, ik_right, ik_left, 20000);
        AssemblyMotionProblem p;
        p.ik = {ik[0].get(), ik[1].get()};
        std::vector<const StateValidator*> used;
        for (const auto& [name, v] : validators) {
          if (!v) throw InputError("validators[\"" + name + "\"] must not be None");
          p.validators[segment_name_from_string(name)] = v.get();
          used.push_back(v.get());
        }
        AssemblyKeyframes& k = p.keyframes;
        k.q_home = to_q12(q_home, *model, "q_home");
        k.q_pregrasp = to_q12(q_pregrasp, *model, "q_pregrasp");
        k.q_grasp = to_q12(q_grasp, *model, "q_grasp");
        k.q_preassembly = to_q12(q_preassembly, *model, "q_preassembly");
        k.q_assembly = to_q12(q_assembly, *model, "q_assembly");
        if (!q_lift.is_none()) k.q_lift = to_q12(q_lift, *model, "q_lift");
        k.parts = {parts.first.value_or(""), parts.second.value_or("")};
        k.gripper_open = to_widths(gripper_open, "gripper_open");
        k.gripper_closed = to_widths(gripper_closed, "gripper_closed");
        AssemblyMotionOptions o;
        o.planner.planner = planner_from_string(planner);
        o.planner.seed = seed;
        o.planner.range = range;
        o.planner.goal_bias = goal_bias;
        o.planner.shortcut_attempts = shortcut_attempts;
        o.segment_time_budget = segment_time_budget;
        o.resolution = resolution;
        o.velocity_scale = velocity_scale;
        o.acceleration_limits = to_vector(acceleration_limits, kDualDof, "acceleration_limits",
                                          ": one limit per joint in rad/s²");
        if (!(o.acceleration_limits.array() > 0).all() || !o.acceleration_limits.allFinite())
          throw InputError("acceleration_limits must be finite and > 0 rad/s²");
        o.dt = dt;
        o.gripper_time = gripper_time;
        o.line.step = line_step;
        o.lift_height = lift_height;
        o.release = release;
        o.retreat_distance = retreat_distance;
        o.clearance = clearance;
        o.workers = workers;
        p.cycle = to_cycle(cycle_release, cycle_place, cycle_home, insert_arm, T_tcp_product,
                           place_candidates, preplace_height, release_width, used);
        return guarded(used, termination, 0.0,
                       [&](const Termination& t) { return plan_assembly_motion(p, o, t); });
      },
      py::arg("model"), py::arg("ik_right"), py::arg("ik_left"), py::arg("validators"),
      py::kw_only(), py::arg("q_home"), py::arg("q_pregrasp"), py::arg("q_grasp"),
      py::arg("q_preassembly"), py::arg("q_assembly"), py::arg("parts"), py::arg("gripper_open"),
      py::arg("gripper_closed"), py::arg("q_lift") = py::none(),
      py::arg("termination") = py::none(), py::arg("planner") = "rrt", py::arg("seed") = 0,
      py::arg("range") = d.planner.range, py::arg("goal_bias") = d.planner.goal_bias,
      py::arg("shortcut_attempts") = d.planner.shortcut_attempts,
      py::arg("segment_time_budget") = d.segment_time_budget, py::arg("resolution") = d.resolution,
      py::arg("velocity_scale") = d.velocity_scale,
      py::arg("acceleration_limits") = Eigen::VectorXd(d.acceleration_limits), py::arg("dt") = d.dt,
      py::arg("gripper_time") = d.gripper_time, py::arg("line_step") = ld.step,
      py::arg("lift_height") = d.lift_height, py::arg("release") = d.release,
      py::arg("retreat_distance") = d.retreat_distance, py::arg("cycle_release") = false,
      py::arg("cycle_place") = false, py::arg("cycle_home") = false, py::arg("insert_arm") = "left",
      py::arg("T_tcp_product") = py::none(), py::arg("place_candidates") = PlaceList{},
      py::arg("preplace_height") = AssemblyCycle{}.preplace_height,
      py::arg("release_width") = py::none(), py::arg("clearance") = d.clearance,
      py::arg("workers") = d.workers,
      "The assembly motion of a search solution, GIL released: to_pregrasp (12-D plan),\n"
      "approach (lines), close, lift (lines), transfer (12-D plan), insert (lines), and with\n"
      "release: release, retreat. validators {segment name: StateValidator} for every moving\n"
      "segment; planner / seed / range (rad, 0 = OMPL's) / goal_bias / shortcut_attempts: the\n"
      "12-D segments' planner (the k-th uses seed + k); keyframes q_* (12,) rad (q_lift None: "
      "straight up by lift_height m); parts\n"
      "(right, left) names (None: that hand takes nothing); jaw widths (2,) m. Each 12-D\n"
      "segment gets segment_time_budget s within `termination` (None: no budget; Ctrl-C\n"
      "still stops it). Every segment is timed from rest to rest within velocity_scale x the\n"
      "URDF velocity limits and acceleration_limits (12,) rad/s², sampled every dt s.\n"
      "The cycle (instead of release): cycle_release: release_insert, retreat_insert (the\n"
      "insert_arm hand opens and backs off retreat_distance m); cycle_place: to_preplace,\n"
      "place_down, place_release, place_retreat with the first of place_candidates\n"
      "[(T_world_product (4, 4), StateValidator once placed)] that plans, the product at\n"
      "T_tcp_product (4, 4) in the placing TCP's frame, preplace_height m above; release_width\n"
      "m: how far the inserting hand opens (None: gripper_open); cycle_home:\n"
      "to_home. Validators: retreat_insert, to_preplace, place_down (or to_home without\n"
      "place) in `validators`. clearance m: the 12-D segments keep the hands and held parts\n"
      "that far off the parts they do not hold where start and goal allow (0: none).\n"
      "workers: threads planning 12-D segments at once (the result is the same for any\n"
      "number; a Python validator is called under the GIL, one at a time).");
}

}  // namespace dualasm::bindings
