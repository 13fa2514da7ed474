#pragma once
// When a long call must stop: a time budget and a stop flag in one object, in the spirit of
// OMPL's PlannerTerminationCondition. Every long call (IK, motion planning, the assembly search,
// grasp-DB creation) takes one, named `termination`, and reports Status::Timeout or
// Status::Cancelled when it fires.
#include <atomic>
#include <chrono>
#include <functional>
#include <memory>

#include "dualasm/core/status.h"

namespace dualasm {

class Termination {
 public:
  using Clock = std::chrono::steady_clock;

  /// Never fires by itself: no time budget; cancel() still stops it.
  Termination();
  /// Fires `time_budget` seconds from now (infinity = no budget; must not be NaN or < 0), or
  /// once `stop` returns true (polled from worker threads, so it must be thread safe).
  explicit Termination(double time_budget, std::function<bool()> stop = {});

  /// A child that fires when this one does, or `time_budget` s from now, whichever is first.
  /// Cancelling the child does not cancel the parent.
  Termination within(double time_budget) const;
  /// A child that also fires when `stop` returns true (e.g. a binding's signal check).
  Termination with_stop(std::function<bool()> stop) const;

  /// True once the budget has run out or the flag is set (latched: stays true).
  bool should_stop() const { return reason() != Status::Success; }
  /// Success while running; Timeout or Cancelled once fired (cancel wins over time).
  Status reason() const;
  /// Sets the stop flag; safe from any thread or a signal handler.
  void cancel() const noexcept;
  bool cancelled() const;
  /// s left of the budget (≥ 0; infinity without one).
  double remaining() const;
  /// The budget's end (Clock::time_point::max() without one).
  Clock::time_point deadline() const { return deadline_; }

 private:
  struct Flag {
    mutable std::atomic<bool> set{false};  // latched from const children
    std::function<bool()> stop;
    std::shared_ptr<const Flag> parent;
  };
  Termination(std::shared_ptr<Flag> flag, Clock::time_point deadline);
  bool flag_fired() const;

  std::shared_ptr<Flag> flag_;
  Clock::time_point deadline_;
};

}  // namespace dualasm
