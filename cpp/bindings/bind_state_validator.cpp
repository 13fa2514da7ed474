// Python bindings of validity: the StateValidator interface, Python-callback and scene
// validators, and the joint-path helpers.
#include <pybind11/functional.h>
#include <pybind11/stl.h>

#include <memory>

#include "bind_planning.h"
#include "convert.h"
#include "dualasm/planning/joint_path.h"
#include "dualasm/planning/scene_validator.h"
#include "dualasm/planning/state_validator.h"

namespace dualasm::bindings {

void bind_state_validator(py::module_& m) {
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
}

}  // namespace dualasm::bindings
