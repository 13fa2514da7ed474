#include <pybind11/stl.h>

#include "convert.h"
#include "dualasm/kinematics/robot_model.h"

namespace dualasm::bindings {

namespace {
py::dict geometry_dict(const LinkGeometry& g) {
  static const char* kinds[] = {"box", "cylinder", "sphere", "mesh"};
  py::dict d;
  d["kind"] = kinds[static_cast<int>(g.kind)];
  d["T_link_geom"] = from_pose(g.T_link_geom);
  d["box_size"] = py::make_tuple(g.box_size.x(), g.box_size.y(), g.box_size.z());
  d["radius"] = g.radius;
  d["length"] = g.length;
  d["mesh_path"] = g.mesh_path;
  d["mesh_scale"] = py::make_tuple(g.mesh_scale.x(), g.mesh_scale.y(), g.mesh_scale.z());
  return d;
}

py::dict visual_dict(const LinkVisual& v) {
  py::dict d = geometry_dict(v.geometry);
  d["name"] = v.name;
  d["material"] = v.material;
  d["rgba"] = v.has_color ? py::object(py::make_tuple(v.rgba[0], v.rgba[1], v.rgba[2], v.rgba[3]))
                          : py::object(py::none());
  d["mesh_uri"] = v.mesh_uri;
  d["mesh_error"] = v.mesh_error;
  return d;
}
}  // namespace

void bind_robot_model(py::module_& m) {
  py::class_<RobotModel, std::shared_ptr<RobotModel>>(
      m, "RobotModel",
      "Immutable robot model parsed from a URDF: links, joints, collision geometry and one\n"
      "KDL chain per arm from the base link to the arm's tip (TCP) link.")
      .def_static(
          "from_urdf_file",
          [](const std::string& path, const std::string& base_link,
             const std::array<std::string, 2>& tip_links,
             const std::vector<std::string>& package_dirs,
             const std::map<std::string, double>& held_joints, const py::handle& T_tip_tcp) {
            RobotModelOptions o;
            o.base_link = base_link;
            o.tip_links = tip_links;
            o.package_dirs = package_dirs;
            o.held_joints = held_joints;
            if (!T_tip_tcp.is_none()) {
              const auto T = to_poses(T_tip_tcp, "T_tip_tcp");
              if (T.size() != 1 && T.size() != 2)
                throw InputError("T_tip_tcp holds " + std::to_string(T.size()) +
                                 " transforms, expected one (4, 4) for both arms or (2, 4, 4) "
                                 "[right, left]");
              o.T_tip_tcp = {T.front(), T.back()};
            }
            return std::make_shared<RobotModel>(RobotModel::from_urdf_file(path, o));
          },
          py::arg("path"), py::kw_only(), py::arg("base_link") = "WAIST",
          py::arg("tip_links") = std::array<std::string, 2>{"RARM_TCP", "LARM_TCP"},
          py::arg("package_dirs") = std::vector<std::string>{},
          py::arg("held_joints") = std::map<std::string, double>{},
          py::arg("T_tip_tcp") = py::none(),
          "Parse a URDF file. tip_links = (right, left); package_dirs resolve package:// mesh\n"
          "URIs; held_joints maps non-arm joints (e.g. CHEST_JOINT0) to fixed values (rad).\n"
          "T_tip_tcp: the fixed offset (m) from each tip link to its TCP, one (4, 4) for both\n"
          "arms or (2, 4, 4) [right, left]; None = the tips are the TCPs. Raises UrdfError\n"
          "naming the file and element on malformed input, InputError on a T_tip_tcp that is\n"
          "not a finite rigid transform.")
      .def_property_readonly("name", &RobotModel::name, "Robot name from the URDF.")
      .def_property_readonly("source", &RobotModel::source, "The URDF file it was read from.")
      .def_property_readonly("base_link", &RobotModel::base_link, "World frame link (WAIST).")
      .def(
          "tip_link",
          [](const RobotModel& r, const std::string& arm) {
            return r.tip_link(arm_from_string(arm));
          },
          py::arg("arm"), "Tip link of 'right' or 'left' (the TCP, or what T_tip_tcp starts from).")
      .def(
          "tcp_link",
          [](const RobotModel& r, const std::string& arm) {
            return r.tcp_link(arm_from_string(arm));
          },
          py::arg("arm"),
          "The link whose frame is the arm's TCP: tip_link(arm), or the '<tip>_tcp' link the\n"
          "model added at T_tip_tcp(arm) below it.")
      .def(
          "T_tip_tcp",
          [](const RobotModel& r, const std::string& arm) {
            return from_pose(r.T_tip_tcp(arm_from_string(arm)));
          },
          py::arg("arm"), "The fixed offset (4, 4), m, from tip_link(arm) to tcp_link(arm).")
      .def(
          "joint_names",
          [](const RobotModel& r, const std::string& arm) {
            return r.joint_names(arm_from_string(arm));
          },
          py::arg("arm"), "The arm's 6 joint names in chain order.")
      .def(
          "joint_limits",
          [](const RobotModel& r, const std::string& arm) {
            const Arm a = arm_from_string(arm);
            return py::make_tuple(Eigen::VectorXd(r.lower_limits(a)),
                                  Eigen::VectorXd(r.upper_limits(a)));
          },
          py::arg("arm"), "(lower (6,), upper (6,)) joint limits in rad.")
      .def(
          "velocity_limits",
          [](const RobotModel& r, const std::string& arm) {
            return Eigen::VectorXd(r.velocity_limits(arm_from_string(arm)));
          },
          py::arg("arm"), "(6,) joint velocity limits in rad/s.")
      .def(
          "fk",
          [](const RobotModel& r, const std::string& arm, const py::handle& q) {
            const Arm a = arm_from_string(arm);
            return from_pose(r.fk(a, to_q6(q, r, a)));
          },
          py::arg("arm"), py::arg("q"),
          "T_world_tcp (4,4) of the arm's TCP link for its joint values q (6,) in rad.")
      .def(
          "link_pose",
          [](const RobotModel& r, const std::string& link, const py::handle& q12) {
            return from_pose(r.link_pose(link, to_q12(q12, r)));
          },
          py::arg("link"), py::arg("q12"), "T_world_link (4,4) for q12 = [right 6, left 6] (rad).")
      .def(
          "link_poses",
          [](const RobotModel& r, const py::handle& q12) {
            std::vector<Eigen::Isometry3d> out;
            r.link_poses(to_q12(q12, r), out);
            return from_poses(out);
          },
          py::arg("q12"), "T_world_link (L,4,4) of every link, in link_names() order.")
      .def(
          "link_names",
          [](const RobotModel& r) {
            std::vector<std::string> names;
            for (const auto& l : r.links()) names.push_back(l.name);
            return names;
          },
          "Every link name, parents before children.")
      .def(
          "link_parent",
          [](const RobotModel& r, const std::string& link) -> py::object {
            const int p = r.links()[r.link_index(link)].parent;
            return p < 0 ? py::object(py::none()) : py::str(r.links()[p].name);
          },
          py::arg("link"), "Parent link name, or None for the root.")
      .def(
          "link_arm",
          [](const RobotModel& r, const std::string& link) -> py::object {
            const int a = r.link_arm(r.link_index(link));
            return a < 0 ? py::object(py::none()) : py::str(to_string(Arm(a)));
          },
          py::arg("link"), "'right'/'left' for links that move with an arm, None for the body.")
      .def(
          "link_collision",
          [](const RobotModel& r, const std::string& link) {
            py::list out;
            for (const auto& g : r.links()[r.link_index(link)].collision)
              out.append(geometry_dict(g));
            return out;
          },
          py::arg("link"),
          "The link's collision shapes: dicts with kind, T_link_geom (4,4), sizes (m).")
      .def(
          "link_visual",
          [](const RobotModel& r, const std::string& link) {
            py::list out;
            for (const auto& v : r.links()[r.link_index(link)].visual) out.append(visual_dict(v));
            return out;
          },
          py::arg("link"),
          "The link's <visual> shapes in file order (drawn, never collision-checked): dicts\n"
          "with the keys of link_collision (kind, T_link_geom (4,4), box_size, radius, length\n"
          "in m, mesh_path, mesh_scale) plus name, material, rgba (4 floats in 0..1, or None\n"
          "when the URDF gives no colour), mesh_uri (as written) and mesh_error: why the mesh\n"
          "file was not found ('' when it was; mesh_path is then '').");
}

}  // namespace dualasm::bindings
