#pragma once
// A Python caller's Termination (or none) joined with a Ctrl-C check, for a call that releases
// the GIL. Python's signal handlers only run on the main thread, which for_each_worker makes
// worker 0, so that worker's polls see Ctrl-C; a KeyboardInterrupt cancels the termination (the
// call ends with Status::Cancelled) and rethrow() raises it once the call is back in Python.
#include <pybind11/pybind11.h>

#include <chrono>
#include <memory>
#include <mutex>
#include <optional>

#include "dualasm/core/termination.h"

namespace dualasm::bindings {

namespace py = pybind11;

class SignalTermination {
 public:
  /// With the GIL held. `budget` > 0 adds a time budget of its own (s) below the caller's.
  explicit SignalTermination(const std::optional<Termination>& caller, double budget = 0.0);

  const Termination& get() const { return termination_; }
  /// With the GIL held: raises the KeyboardInterrupt the signal check caught, if any.
  void rethrow();

 private:
  struct State {
    std::mutex mutex;
    std::chrono::steady_clock::time_point last = std::chrono::steady_clock::now();
    std::optional<py::error_already_set> error;
  };
  std::shared_ptr<State> state_ = std::make_shared<State>();
  Termination termination_;
};

/// Registers Status and Termination.
void bind_termination(py::module_& m);

}  // namespace dualasm::bindings
