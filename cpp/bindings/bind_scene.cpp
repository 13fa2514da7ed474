#include <pybind11/stl.h>

#include <cmath>
#include <limits>

#include "bind_mesh.h"
#include "convert.h"
#include "dualasm/collision/collision_scene.h"

namespace dualasm::bindings {

namespace {

py::array_t<bool> to_bool_array(const std::vector<std::uint8_t>& flags) {
  py::array_t<bool> out(static_cast<py::ssize_t>(flags.size()));
  bool* p = out.mutable_data();
  for (std::size_t i = 0; i < flags.size(); ++i) p[i] = flags[i] != 0;
  return out;
}

HeldParts held_or_empty(const std::optional<HeldParts>& held) { return held ? *held : HeldParts{}; }

Eigen::Vector2d to_vec2(const py::handle& h, const std::string& what) {
  auto M = to_matrix(py::array_t<double>::ensure(h).reshape({1, -1}), 2, what);
  return Eigen::Vector2d(M(0, 0), M(0, 1));
}

}  // namespace

void bind_scene(py::module_& m) {
  py::class_<HeldParts>(
      m, "HeldParts",
      "Per-query state of both hands: the object each holds (at T_tcp_obj) and its jaw width.")
      .def(py::init<>(), "Nothing held, both hands open (jaw width = the hand's max_width).")
      .def(
          "hold",
          [](HeldParts& h, const std::string& arm, const std::string& object,
             const py::handle& T_tcp_obj) {
            h.part[static_cast<std::size_t>(arm_index(arm_from_string(arm)))] =
                HeldPart{object, to_pose(T_tcp_obj, "T_tcp_obj")};
          },
          py::arg("arm"), py::arg("object"), py::arg("T_tcp_obj"),
          "The hand of 'right'/'left' holds scene object `object` at T_tcp_obj (4, 4).")
      .def(
          "release",
          [](HeldParts& h, const std::string& arm) {
            h.part[static_cast<std::size_t>(arm_index(arm_from_string(arm)))].reset();
          },
          py::arg("arm"), "The arm's hand holds nothing.")
      .def(
          "held",
          [](const HeldParts& h, const std::string& arm) -> py::object {
            const auto& p = h.part[static_cast<std::size_t>(arm_index(arm_from_string(arm)))];
            if (!p) return py::none();
            return py::make_tuple(p->object, from_pose(p->T_tcp_obj));
          },
          py::arg("arm"), "(object, T_tcp_obj (4, 4)) held by the arm's hand, or None.")
      .def(
          "set_jaw_width",
          [](HeldParts& h, const std::string& arm, double width) {
            if (!std::isnan(width) && !(std::isfinite(width) && width >= 0.0))
              throw InputError("jaw_width must be a length ≥ 0 in m (or NaN for open), got " +
                               std::to_string(width));
            h.jaw_width[static_cast<std::size_t>(arm_index(arm_from_string(arm)))] = width;
          },
          py::arg("arm"), py::arg("jaw_width"),
          "Jaw width of the arm's hand in m; NaN = fully open (max_width).")
      .def(
          "jaw_width",
          [](const HeldParts& h, const std::string& arm) {
            return h.jaw_width[static_cast<std::size_t>(arm_index(arm_from_string(arm)))];
          },
          py::arg("arm"), "Jaw width of the arm's hand in m (NaN = fully open).");

  py::class_<Clearance>(m, "Clearance", "The closest checked pair of a state.")
      .def_readonly("distance", &Clearance::distance, "m; 0 when the pair collides.")
      .def_readonly("a", &Clearance::a)
      .def_readonly("b", &Clearance::b)
      .def("__repr__", [](const Clearance& c) {
        return "Clearance(" + std::to_string(c.distance) + " m, " + c.a + " - " + c.b + ")";
      });

  py::class_<CollisionScene>(
      m, "CollisionScene",
      "Table, parts, the robot's links posed by FK, a hand on each TCP and held parts, with an\n"
      "allowed-collision matrix. Queries are thread-safe and release the GIL. A body fully\n"
      "inside a closed mesh collides (containment is tested where surfaces do not meet).")
      .def(py::init([](std::shared_ptr<RobotModel> robot, std::shared_ptr<HandModel> hand,
                       bool containment) {
             CollisionSceneOptions o;
             o.containment = containment;
             return std::make_unique<CollisionScene>(std::move(robot), std::move(hand), o);
           }),
           py::arg("robot").none(true), py::arg("hand").none(true), py::kw_only(),
           py::arg("containment") = true,
           "robot: RobotModel or None (hand-only scene); hand: HandModel or None. containment:\n"
           "report bodies fully inside closed meshes (False = FCL's surface-only answer).")
      .def_property(
          "containment", [](const CollisionScene& s) { return s.options().containment; },
          [](CollisionScene& s, bool on) {
            CollisionSceneOptions o = s.options();
            o.containment = on;
            s.set_options(o);
          },
          "Whether bodies fully inside closed meshes are reported.")
      .def(
          "set_table",
          [](CollisionScene& s, double top_height, const py::handle& size, const py::handle& center,
             double thickness) {
            s.set_table(top_height, to_vec2(size, "size"), to_vec2(center, "center"), thickness);
          },
          py::arg("top_height"), py::arg("size"), py::arg("center"), py::arg("thickness") = 0.05,
          "Box table \"table\": top face at z = top_height (m, world), extent size = (sx, sy) m\n"
          "centred at center = (cx, cy) m, thickness m deep.")
      .def("remove_table", &CollisionScene::remove_table, "Remove the table.")
      .def(
          "add_object",
          [](CollisionScene& s, const std::string& name, const py::handle& mesh,
             const py::handle& T_world_obj) {
            TriangleMesh t = to_triangle_mesh(mesh, "object \"" + name + "\"");
            const Eigen::Isometry3d T = to_pose(T_world_obj, "T_world_obj");
            py::gil_scoped_release release;
            s.add_object(name, t, T);
          },
          py::arg("name"), py::arg("mesh"), py::arg("T_world_obj"),
          "Add part `name`: mesh (TriangleMesh or (V, F), object frame, m) at T_world_obj (4, 4).")
      .def(
          "set_object_pose",
          [](CollisionScene& s, const std::string& name, const py::handle& T) {
            s.set_object_pose(name, to_pose(T, "T_world_obj"));
          },
          py::arg("name"), py::arg("T_world_obj"), "Move part `name` to T_world_obj (4, 4).")
      .def(
          "object_pose",
          [](const CollisionScene& s, const std::string& name) {
            return from_pose(s.object_pose(name));
          },
          py::arg("name"), "T_world_obj (4, 4) of part `name`.")
      .def("remove_object", &CollisionScene::remove_object, py::arg("name"), "Remove part `name`.")
      .def(
          "object_mesh",
          [](const CollisionScene& s, const std::string& name) {
            return std::const_pointer_cast<CollisionMesh>(s.object_mesh(name));
          },
          py::arg("name"), "The shared CollisionMesh of part `name`.")
      .def("allow", &CollisionScene::allow, py::arg("a"), py::arg("b"),
           "Never report collisions between bodies a and b (link, hand, table or object names).")
      .def("allowed", &CollisionScene::allowed, py::arg("a"), py::arg("b"),
           "Whether the allowed-collision matrix excludes the pair (a, b).")
      .def("body_names", &CollisionScene::body_names,
           "Every body: links with geometry, right_hand, left_hand, table, objects.")
      .def("mesh_warnings", &CollisionScene::mesh_warnings,
           "[(body, problem)] for robot and hand meshes that are open or degenerate.")
      .def(
          "check_hand",
          [](const CollisionScene& s, const std::string& arm, double jaw_width,
             const py::handle& T_world_tcp, const std::vector<std::string>& against,
             const std::optional<std::pair<std::string, py::object>>& held, int workers) {
            const auto T = to_poses(T_world_tcp, "T_world_tcp");
            std::optional<HeldPart> h;
            if (held) h = HeldPart{held->first, to_pose(held->second, "held T_tcp_obj")};
            const Arm a = arm_from_string(arm);
            std::vector<std::uint8_t> flags;
            {
              py::gil_scoped_release release;
              flags = s.check_hand(a, jaw_width, T, against, h, workers);
            }
            return to_bool_array(flags);
          },
          py::arg("arm"), py::arg("jaw_width"), py::arg("T_world_tcp"), py::arg("against"),
          py::kw_only(), py::arg("held") = py::none(), py::arg("workers") = 1,
          "For T_world_tcp (N, 4, 4): does the hand at jaw_width (m), with held = (object,\n"
          "T_tcp_obj) if given, collide with the static bodies `against`? bool (N,), True =\n"
          "collides. `arm` selects the hand's allowed-collision row. GIL released.")
      .def(
          "check_hand_pairs",
          [](const CollisionScene& s, double jaw_width_right, const py::handle& T_right,
             double jaw_width_left, const py::handle& T_left, const std::optional<HeldParts>& held,
             int workers) {
            const auto Tr = to_poses(T_right, "T_right");
            const auto Tl = to_poses(T_left, "T_left");
            const HeldParts h = held_or_empty(held);
            std::vector<std::uint8_t> flags;
            {
              py::gil_scoped_release release;
              flags = s.check_hand_pairs(jaw_width_right, Tr, jaw_width_left, Tl, h, workers);
            }
            return to_bool_array(flags);
          },
          py::arg("jaw_width_right"), py::arg("T_right"), py::arg("jaw_width_left"),
          py::arg("T_left"), py::kw_only(), py::arg("held") = py::none(), py::arg("workers") = 1,
          "For each i: does the right hand at T_right[i] collide with the left hand at T_left[i]\n"
          "(world, (N, 4, 4) each), with the parts in `held` (HeldParts)? bool (N,).")
      .def(
          "is_valid",
          [](const CollisionScene& s, const py::handle& q12, const std::optional<HeldParts>& held) {
            const Vector12 q = to_q12(q12, *s.robot());
            const HeldParts h = held_or_empty(held);
            py::gil_scoped_release release;
            return s.is_valid(q, h);
          },
          py::arg("q12"), py::arg("held") = py::none(),
          "Is q12 (12,) rad collision-free, with the hands and parts of `held` (HeldParts)?")
      .def(
          "is_valid_batch",
          [](const CollisionScene& s, const py::handle& Q, const std::optional<HeldParts>& held,
             int workers) {
            const Eigen::MatrixXd M = to_matrix(Q, kDualDof, "Q");
            const HeldParts h = held_or_empty(held);
            std::vector<std::uint8_t> flags;
            {
              py::gil_scoped_release release;
              flags = s.is_valid_batch(M, h, workers);
            }
            return to_bool_array(flags);
          },
          py::arg("Q"), py::arg("held") = py::none(), py::kw_only(), py::arg("workers") = 1,
          "is_valid for each row of Q (N, 12) rad: bool (N,), True = valid. GIL released.")
      .def(
          "colliding_pairs",
          [](const CollisionScene& s, const py::handle& q12, const std::optional<HeldParts>& held) {
            const Vector12 q = to_q12(q12, *s.robot());
            const HeldParts h = held_or_empty(held);
            py::gil_scoped_release release;
            return s.colliding_pairs(q, h);
          },
          py::arg("q12"), py::arg("held") = py::none(),
          "Every colliding body pair [(a, b)] of q12 (12,) rad; empty when valid.")
      .def(
          "colliding_pairs_batch",
          [](const CollisionScene& s, const py::handle& Q, const std::vector<HeldParts>& held,
             int workers) {
            const Eigen::MatrixXd M = to_matrix(Q, kDualDof, "Q");
            py::gil_scoped_release release;
            return s.colliding_pairs_batch(M, held, workers);
          },
          py::arg("Q"), py::arg("held"), py::kw_only(), py::arg("workers") = 1,
          "colliding_pairs for each row of Q (N, 12) rad, held[i] (HeldParts) its hands' state\n"
          "(N entries, or one for all rows): [[(a, b)]] per row. GIL released.")
      .def(
          "min_distance",
          [](const CollisionScene& s, const py::handle& q12, const std::optional<HeldParts>& held) {
            const Vector12 q = to_q12(q12, *s.robot());
            const HeldParts h = held_or_empty(held);
            py::gil_scoped_release release;
            return s.min_distance(q, h);
          },
          py::arg("q12"), py::arg("held") = py::none(),
          "Clearance: the smallest distance (m) over the checked pairs of q12, and the pair.")
      .def(
          "hands_clear",
          [](const CollisionScene& s, const py::handle& q12, const std::optional<HeldParts>& held,
             double clearance) {
            const Vector12 q = to_q12(q12, *s.robot());
            const HeldParts h = held_or_empty(held);
            if (!(clearance >= 0) || !std::isfinite(clearance))
              throw InputError("clearance must be a finite distance >= 0 m, got " +
                               std::to_string(clearance));
            py::gil_scoped_release release;
            return s.hands_clear(q, h, clearance);
          },
          py::arg("q12"), py::arg("held") = py::none(), py::kw_only(), py::arg("clearance"),
          "Whether every hand and held part keeps at least clearance m from every object it does\n"
          "not hold (pairs the matrix allows excepted).");
}

}  // namespace dualasm::bindings
