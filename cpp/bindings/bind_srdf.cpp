#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "convert.h"
#include "dualasm/io/srdf.h"

namespace dualasm::bindings {

void bind_srdf(py::module_& m) {
  py::class_<DisabledCollision>(m, "DisabledCollision",
                                "A link pair the collision scene skips (<disable_collisions>).")
      .def_readonly("link1", &DisabledCollision::link1, "One link of the pair.")
      .def_readonly("link2", &DisabledCollision::link2, "The other link.")
      .def_readonly("reason", &DisabledCollision::reason, "As written (\"Always\", ...).")
      .def("__iter__",
           [](const DisabledCollision& d) {
             return py::iter(py::make_tuple(d.link1, d.link2));  // a, b = pair
           })
      .def("__repr__", [](const DisabledCollision& d) {
        return "DisabledCollision('" + d.link1 + "', '" + d.link2 + "')";
      });

  py::class_<GroupState>(m, "GroupState", "A named joint configuration (<group_state>).")
      .def_readonly("name", &GroupState::name, "The state's name (\"initial\", ...).")
      .def_readonly("group", &GroupState::group, "The group it sets.")
      .def_property_readonly(
          "joints",
          [](const GroupState& s) {
            py::dict d;  // file order
            for (const auto& [name, value] : s.joints) d[py::str(name)] = value;
            return d;
          },
          "{joint name: value (rad or m)}, in file order.")
      .def("__repr__",
           [](const GroupState& s) { return "GroupState('" + s.name + "', '" + s.group + "')"; });

  py::class_<Srdf>(m, "Srdf",
                   "An SRDF checked against its robot: disabled link pairs and group states.")
      .def_readonly("robot_name", &Srdf::robot_name, "The <robot name=...> attribute.")
      .def_readonly("source", &Srdf::source, "The file read.")
      .def_readonly("disabled_collisions", &Srdf::disabled_collisions,
                    "Link pairs the collision scene skips, in file order.")
      .def_readonly("group_states", &Srdf::group_states,
                    "Named joint configurations, in file order.")
      .def(
          "group_state",
          [](const Srdf& s, const std::string& name) -> py::object {
            const GroupState* g = s.group_state(name);
            return g ? py::cast(*g) : py::none();
          },
          py::arg("name"), "The group state called name, or None.");

  m.def("read_srdf_file", &read_srdf_file, py::arg("path"), py::arg("model"),
        "Read an SRDF for `model`. Raises SrdfError (a UrdfError) naming the file and element on\n"
        "malformed XML, a root other than <robot>, a missing attribute, or a link or joint the\n"
        "URDF lacks.");
  m.def("read_srdf_string", &read_srdf_string, py::arg("xml"), py::arg("model"),
        py::arg("source") = "<string>", "read_srdf_file for SRDF text; source names it.");
  m.def(
      "group_state_q12",
      [](const GroupState& state, const RobotModel& model, const std::string& source) {
        return Eigen::VectorXd(group_state_q12(state, model, source));
      },
      py::arg("state"), py::arg("model"), py::arg("source") = "<srdf>",
      "q12 (12,) rad of a group state: its 12 arm joint values. SrdfError if one is missing\n"
      "or outside the URDF limits.");
  m.def(
      "initial_pose",
      [](const RobotModel& model, const Srdf* srdf) {
        return Eigen::VectorXd(initial_pose(model, srdf));
      },
      py::arg("model"), py::arg("srdf") = nullptr,
      "The robot's initial pose q12 (12,) rad: the SRDF's group state \"initial\" when it has\n"
      "one, else the URDF's zero configuration.");
}

}  // namespace dualasm::bindings
