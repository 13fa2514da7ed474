#pragma once
// What the planning bindings share: q12 / path conversions, the Python-callback validator, and
// running a planning call with the GIL released under a termination that also sees Ctrl-C and
// a failing callback.
#include <pybind11/pybind11.h>

#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "convert.h"
#include "dualasm/core/termination.h"
#include "dualasm/planning/joint_path.h"
#include "dualasm/planning/state_validator.h"
#include "signal_termination.h"

namespace dualasm::bindings {

/// A (12,) array (rad), finite; the message names `what` and the expected order.
Vector12 to_v12(const py::handle& h, const std::string& what);
/// An (N, 12) array of waypoints (rad).
JointPath to_path(const py::handle& h, const std::string& what);
/// Waypoints as an (N, 12) array.
py::array_t<double> from_path(const JointPath& path);
/// [(a, b), ...]
py::list pairs_list(const std::vector<CollisionPair>& pairs);

/// The planning area's parts, registered by bind_motion_planner (module.cpp's entry for it):
/// validators and joint paths, straight lines, the assembly motion.
void bind_state_validator(py::module_& m);
void bind_straight_line(py::module_& m);
void bind_assembly_motion(py::module_& m);

/// A validator calling Python: takes the GIL per call. An exception in the callable is kept
/// and re-raised when the C++ call returns; the state counts as invalid meanwhile.
class CallbackValidator : public StateValidator {
 public:
  CallbackValidator(py::function is_valid, py::object describe)
      : is_valid_(std::move(is_valid)), describe_(std::move(describe)) {}
  ~CallbackValidator() override {
    py::gil_scoped_acquire gil;
    is_valid_ = py::function();
    describe_ = py::object();
    error_.reset();
  }
  bool is_valid(const Vector12& q) const override {
    py::gil_scoped_acquire gil;
    if (failed()) return false;
    try {
      return py::cast<bool>(is_valid_(py::array_t<double>(kDualDof, q.data())));
    } catch (py::error_already_set& e) {
      keep(std::move(e));
    } catch (const py::cast_error&) {
      keep_message("the validity callable must return a bool");
    }
    return false;
  }
  std::vector<CollisionPair> describe_collision(const Vector12& q) const override {
    py::gil_scoped_acquire gil;
    if (describe_.is_none() || failed()) return {};
    try {
      return py::cast<std::vector<CollisionPair>>(
          describe_(py::array_t<double>(kDualDof, q.data())));
    } catch (py::error_already_set& e) {
      keep(std::move(e));
    }
    return {};
  }
  /// With the GIL held: raise a kept exception, if any.
  void rethrow() const {
    std::lock_guard<std::mutex> lock(mutex_);
    if (error_) {
      py::error_already_set e = std::move(*error_);
      error_.reset();
      throw e;
    }
    if (!message_.empty()) {
      const std::string m = message_;
      message_.clear();
      throw InputError(m);
    }
  }
  bool failed() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return error_.has_value() || !message_.empty();
  }

 private:
  void keep(py::error_already_set&& e) const {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!error_) error_.emplace(std::move(e));
  }
  void keep_message(const std::string& m) const {
    std::lock_guard<std::mutex> lock(mutex_);
    if (message_.empty()) message_ = m;
  }
  py::function is_valid_;
  py::object describe_;
  mutable std::mutex mutex_;
  mutable std::optional<py::error_already_set> error_;
  mutable std::string message_;
};

/// Runs `call(termination)` with the GIL released. The termination is the caller's (None:
/// `default_budget` s; 0: no budget) joined with Ctrl-C and with the failure of any Python
/// validator among `validators`: a callback that raises stops the call, and its exception is
/// raised once the call has returned (before a KeyboardInterrupt the signal check caught).
template <class Call>
auto guarded(const std::vector<const StateValidator*>& validators,
             const std::optional<Termination>& termination, double default_budget, Call&& call) {
  SignalTermination guard(termination, termination ? 0.0 : default_budget);
  std::vector<const CallbackValidator*> callbacks;
  for (const StateValidator* v : validators)
    if (const auto* c = dynamic_cast<const CallbackValidator*>(v)) callbacks.push_back(c);
  const Termination t = callbacks.empty() ? guard.get() : guard.get().with_stop([callbacks] {
    for (const CallbackValidator* c : callbacks)
      if (c->failed()) return true;
    return false;
  });
  std::optional<decltype(call(t))> out;
  {
    py::gil_scoped_release release;
    out.emplace(call(t));
  }
  for (const CallbackValidator* c : callbacks) c->rethrow();
  guard.rethrow();
  return std::move(*out);
}

}  // namespace dualasm::bindings
