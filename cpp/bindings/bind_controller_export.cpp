// Controller export: ROS JointTrajectory per arm and both, gripper commands as timed events.
#include <pybind11/stl.h>

#include "convert.h"
#include "dualasm/io/controller_export.h"

namespace dualasm::bindings {

void bind_controller_export(py::module_& m) {
  py::class_<JointTrajectoryPoint>(m, "JointTrajectoryPoint",
                                   "One trajectory_msgs/JointTrajectoryPoint.")
      .def_readonly("positions", &JointTrajectoryPoint::positions, "rad, in joint_names order.")
      .def_readonly("velocities", &JointTrajectoryPoint::velocities, "rad/s.")
      .def_readonly("time_from_start", &JointTrajectoryPoint::time_from_start,
                    "s from the plan's first sample.");

  py::class_<JointTrajectory>(m, "JointTrajectory",
                              "One trajectory_msgs/JointTrajectory (header stamp zero).")
      .def_readonly("joint_names", &JointTrajectory::joint_names, "The joints, in column order.")
      .def_readonly("points", &JointTrajectory::points, "One JointTrajectoryPoint per sample.")
      .def("__len__", [](const JointTrajectory& t) { return t.points.size(); });

  py::class_<GripperEvent> event(m, "GripperEvent", "A control_msgs/GripperCommand at a time.");
  event.attr("DEFAULT_MAX_EFFORT") = kGripperEffort;  // N, what every event asks for
  event.def_readonly("time_from_start", &GripperEvent::time_from_start, "s.")
      .def_readonly("position", &GripperEvent::position, "m: the jaw width to reach.")
      .def_readonly("max_effort", &GripperEvent::max_effort, "N.")
      .def("__repr__", [](const GripperEvent& e) {
        return "GripperEvent(t=" + yaml_double(e.time_from_start) +
               " s, position=" + yaml_double(e.position) + " m)";
      });

  py::class_<ControllerExport>(m, "ControllerExport",
                               "A plan for a controller: three JointTrajectory and the gripper "
                               "events per arm.")
      .def_readonly("right_arm", &ControllerExport::right_arm, "The six RARM joints.")
      .def_readonly("left_arm", &ControllerExport::left_arm, "The six LARM joints.")
      .def_readonly("both_arms", &ControllerExport::both_arms, "All twelve, [right 6, left 6].")
      .def_readonly("grippers", &ControllerExport::grippers,
                    "[right events, left events], each in time order.");

  m.def(
      "build_controller_export",
      [](const py::handle& times, const py::handle& q,
         const std::vector<std::pair<int, int>>& segments, const py::handle& gripper_widths,
         const std::vector<std::string>& joint_names) {
        const Eigen::MatrixXd Q = to_rows(q, "q", ": one row [right 6, left 6] rad per time");
        const Eigen::VectorXd t =
            to_vector(times, Q.rows(), "times", ": one time (s) per row of q");
        const Eigen::MatrixXd W =
            to_rows(gripper_widths, "gripper_widths", ": one row [right, left] m per time");
        return build_controller_export(t, Q, segments, W, joint_names);
      },
      py::arg("times"), py::arg("q"), py::arg("segments"), py::arg("gripper_widths"),
      py::arg("joint_names"),
      "The controller export of a trajectory: times (T,) s non-decreasing; q (T, 12) rad\n"
      "[right 6, left 6]; segments [(start, end)] sample index spans (empty: the whole\n"
      "trajectory); gripper_widths (T, 2) m [right, left]; joint_names the 12 names in q's order.\n"
      "Velocities (rad/s) are central differences within each segment, 0 at its ends; a gripper\n"
      "event at t = 0 and whenever a jaw starts moving, to the width it reaches, at\n"
      "GripperEvent.DEFAULT_MAX_EFFORT N. InputError names the argument on a wrong size or a "
      "non-finite value.");
  m.def(
      "ros_duration",
      [](double seconds) {
        const RosDuration d = ros_duration(seconds);
        return py::make_tuple(d.sec, d.nanosec);
      },
      py::arg("seconds"), "(sec, nanosec) of a time in s, rounded to the nearest ns.");
  m.def("yaml_double", &yaml_double, py::arg("x"),
        "The shortest text YAML reads back as the float x, bit for bit.");
  m.def(
      "ros_export_files",
      [](const ControllerExport& e) {
        py::dict d;  // file order
        for (const auto& [name, text] : ros_export_files(e)) d[py::str(name)] = text;
        return d;
      },
      py::arg("export"),
      "{file name: YAML text}: right_arm.yaml, left_arm.yaml, both_arms.yaml, grippers.yaml.");
  m.def(
      "write_ros_export",
      [](const ControllerExport& e, const std::string& folder) {
        std::vector<std::pair<std::string, std::filesystem::path>> files;
        {
          py::gil_scoped_release release;
          files = write_ros_export(e, folder);
        }
        py::dict d;
        for (const auto& [name, path] : files) d[py::str(name)] = path.string();
        return d;
      },
      py::arg("export"), py::arg("folder"),
      "Write ros_export_files into folder (created), through a temporary folder inside it so no\n"
      "file is left half written. InputError if folder exists and is not a folder. Returns\n"
      "{file name: path}.");
}

}  // namespace dualasm::bindings
