#include <pybind11/pybind11.h>

#include "dualasm/core/errors.h"

namespace py = pybind11;

namespace dualasm::bindings {

void bind_errors(py::module_& m) {
  // InputError derives from ValueError so `except ValueError` keeps working for callers.
  // Translators run newest first, so the subclasses are registered after their base.
  auto& input_error = py::register_exception<InputError>(m, "InputError", PyExc_ValueError);
  auto& urdf_error = py::register_exception<UrdfError>(m, "UrdfError", input_error.ptr());
  py::register_exception<SrdfError>(m, "SrdfError", urdf_error.ptr());
  py::register_exception<MeshError>(m, "MeshError", input_error.ptr());
  py::register_exception<HandError>(m, "HandError", input_error.ptr());
}

}  // namespace dualasm::bindings
