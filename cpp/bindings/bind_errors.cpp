#include <pybind11/pybind11.h>

#include <cstring>

#include "dualasm/core/errors.h"

namespace py = pybind11;

namespace dualasm::bindings {

namespace {

/// Sets `type` with the message of `e`, decoded with backslash escapes: a message quoting
/// a file's bytes (a mesh token, a URDF value) may not be UTF-8, and pybind's own translator
/// would then raise a UnicodeDecodeError in place of the typed error.
void set_error(PyObject* type, const std::exception& e) {
  const char* what = e.what();
  PyObject* text =
      PyUnicode_DecodeUTF8(what, static_cast<Py_ssize_t>(std::strlen(what)), "backslashreplace");
  if (!text) return;  // the decoder's own error (memory) stays set
  PyErr_SetObject(type, text);
  Py_DECREF(text);
}

}  // namespace

void bind_errors(py::module_& m) {
  // InputError derives from ValueError so `except ValueError` keeps working for callers.
  // The types live as long as the interpreter (never destroyed after it is finalized).
  static PyObject* input_error =
      (new py::exception<InputError>(m, "InputError", PyExc_ValueError))->ptr();
  static PyObject* urdf_error = (new py::exception<UrdfError>(m, "UrdfError", input_error))->ptr();
  static PyObject* srdf_error = (new py::exception<SrdfError>(m, "SrdfError", urdf_error))->ptr();
  static PyObject* mesh_error = (new py::exception<MeshError>(m, "MeshError", input_error))->ptr();
  static PyObject* hand_error = (new py::exception<HandError>(m, "HandError", input_error))->ptr();
  // One translator, most derived first.
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const SrdfError& e) {
      set_error(srdf_error, e);
    } catch (const UrdfError& e) {
      set_error(urdf_error, e);
    } catch (const MeshError& e) {
      set_error(mesh_error, e);
    } catch (const HandError& e) {
      set_error(hand_error, e);
    } catch (const InputError& e) {
      set_error(input_error, e);
    }
  });
}

}  // namespace dualasm::bindings
