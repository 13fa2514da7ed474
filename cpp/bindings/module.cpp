// dualasm._core: registers each concept's bindings in dependency order.
#include <pybind11/pybind11.h>

namespace py = pybind11;

namespace dualasm::bindings {
void bind_errors(py::module_& m);
void bind_termination(py::module_& m);
void bind_robot_model(py::module_& m);
void bind_srdf(py::module_& m);
void bind_ik_solver(py::module_& m);
void bind_mesh(py::module_& m);
void bind_hand(py::module_& m);
void bind_scene(py::module_& m);
void bind_motion_planner(py::module_& m);
void bind_time_parameterization(py::module_& m);
void bind_assembly_search(py::module_& m);
void bind_handover_search(py::module_& m);
void bind_rasterizer(py::module_& m);
void bind_controller_export(py::module_& m);
}  // namespace dualasm::bindings

PYBIND11_MODULE(_core, m) {
  using namespace dualasm::bindings;
  m.doc() =
      "dualasm C++ core: robot model, IK, collision, assembly search, motion planning, "
      "rasterizer.";
  m.attr("__version__") = VERSION_INFO;
  bind_errors(m);
  bind_termination(m);
  bind_robot_model(m);
  bind_srdf(m);
  bind_ik_solver(m);
  bind_mesh(m);
  bind_hand(m);
  bind_scene(m);
  bind_motion_planner(m);
  bind_time_parameterization(m);
  bind_assembly_search(m);
  bind_handover_search(m);
  bind_rasterizer(m);
  bind_controller_export(m);
}
