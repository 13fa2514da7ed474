// Status and Termination: one outcome enum and one "when to stop" object for every long call.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <limits>
#include <string>

#include "signal_termination.h"

namespace dualasm::bindings {

namespace {
constexpr auto kSignalPollPeriod = std::chrono::milliseconds(20);
}  // namespace

SignalTermination::SignalTermination(const std::optional<Termination>& caller, double budget) {
  const Termination base = caller ? *caller : Termination();
  std::shared_ptr<State> state = state_;
  termination_ = base.with_stop([state] {
    const auto now = std::chrono::steady_clock::now();
    std::lock_guard<std::mutex> lock(state->mutex);
    if (state->error) return true;
    if (now - state->last < kSignalPollPeriod) return false;
    state->last = now;
    py::gil_scoped_acquire gil;
    if (PyErr_CheckSignals() == 0) return false;
    state->error.emplace();  // fetches the pending KeyboardInterrupt
    return true;
  });
  if (budget > 0) termination_ = termination_.within(budget);
}

void SignalTermination::rethrow() {
  std::optional<py::error_already_set> error;
  {
    std::lock_guard<std::mutex> lock(state_->mutex);
    error.swap(state_->error);
  }
  if (error) throw std::move(*error);
}

void bind_termination(py::module_& m) {
  py::enum_<Status>(m, "Status",
                    "Outcome of every long call: a motion query, a straight line, the assembly\n"
                    "search and a whole plan (cf. OMPL's PlannerStatus). str() is the name\n"
                    "plan.json stores.")
      .value("success", Status::Success, "A solution (a valid path, a solved search, a plan).")
      .value("infeasible", Status::Infeasible, "No solution as posed; everything was examined.")
      .value("timeout", Status::Timeout, "The termination's time budget ran out.")
      .value("cancelled", Status::Cancelled, "The termination's stop flag fired (Ctrl-C).")
      .value("invalid_start", Status::InvalidStart, "A motion's start is invalid.")
      .value("invalid_goal", Status::InvalidGoal, "A motion's goal is invalid.")
      .def("__str__", [](Status s) { return std::string(to_string(s)); })
      .def_property_readonly(
          "label", [](Status s) { return std::string(to_string(s)); },
          "The name stored in plan.json: 'success', 'timeout', ...")
      // Like a Python str-enum's value (what plan.json and --json print); int(s) is the number.
      .def_property_readonly(
          "value", [](Status s) { return std::string(to_string(s)); },
          "The label ('success', ...), as a str-enum's value; int(status) gives the number.")
      .def_static("parse", &status_from_string, py::arg("label"),
                  "The Status of a label ('success', ...); unknown labels raise InputError.");

  const double inf = std::numeric_limits<double>::infinity();
  py::class_<Termination>(m, "Termination",
                          "When a long call must stop: a time budget (s) and a stop flag in one\n"
                          "object (cf. OMPL's PlannerTerminationCondition). Pass it as\n"
                          "termination= to any long call; copies share the flag, so cancel()\n"
                          "from another thread ends the call with Status.cancelled.")
      .def(py::init([](double time_budget) { return Termination(time_budget); }),
           py::arg("time_budget") = inf, "Fires time_budget s from now (inf = never by itself).")
      .def("within", &Termination::within, py::arg("time_budget"),
           "A child that also fires time_budget s from now; cancelling it leaves this one.")
      .def("should_stop", &Termination::should_stop, "True once out of time or cancelled.")
      .def_property_readonly("reason", &Termination::reason,
                             "Status.success while running, else timeout or cancelled.")
      .def("cancel", &Termination::cancel, "Set the stop flag (thread safe).")
      .def_property_readonly("cancelled", &Termination::cancelled, "The stop flag is set.")
      .def_property_readonly("remaining", &Termination::remaining,
                             "s left of the budget (inf without one).")
      .def("__repr__", [](const Termination& t) {
        const double left = t.remaining();
        return "Termination(remaining=" +
               (std::isinf(left) ? std::string("inf") : std::to_string(left)) + " s, " +
               to_string(t.reason()) + ")";
      });
}

}  // namespace dualasm::bindings
