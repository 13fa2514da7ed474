#include "dualasm/core/termination.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "dualasm/core/errors.h"

namespace dualasm {

namespace {

Termination::Clock::time_point deadline_after(double seconds) {
  if (std::isnan(seconds) || seconds < 0)
    throw InputError("time_budget must be >= 0 s (or infinity), got " + std::to_string(seconds));
  const auto now = Termination::Clock::now();
  // Beyond ~100 years is "no budget": it keeps the time_point arithmetic from overflowing.
  if (!(seconds < 3e9)) return Termination::Clock::time_point::max();
  return now + std::chrono::duration_cast<Termination::Clock::duration>(
                   std::chrono::duration<double>(seconds));
}

}  // namespace

Termination::Termination() : flag_(std::make_shared<Flag>()), deadline_(Clock::time_point::max()) {}

Termination::Termination(double time_budget, std::function<bool()> stop)
    : flag_(std::make_shared<Flag>()), deadline_(deadline_after(time_budget)) {
  flag_->stop = std::move(stop);
}

Termination::Termination(std::shared_ptr<Flag> flag, Clock::time_point deadline)
    : flag_(std::move(flag)), deadline_(deadline) {}

Termination Termination::within(double time_budget) const {
  auto child = std::make_shared<Flag>();
  child->parent = flag_;
  return {child, std::min(deadline_, deadline_after(time_budget))};
}

Termination Termination::with_stop(std::function<bool()> stop) const {
  auto child = std::make_shared<Flag>();
  child->parent = flag_;
  child->stop = std::move(stop);
  return {child, deadline_};
}

bool Termination::flag_fired() const {
  for (const Flag* f = flag_.get(); f != nullptr; f = f->parent.get()) {
    if (f->set.load(std::memory_order_relaxed)) return true;
    if (f->stop && f->stop()) {
      f->set.store(true, std::memory_order_relaxed);  // latch
      return true;
    }
  }
  return false;
}

Status Termination::reason() const {
  if (flag_fired()) return Status::Cancelled;
  if (deadline_ != Clock::time_point::max() && Clock::now() >= deadline_) return Status::Timeout;
  return Status::Success;
}

void Termination::cancel() const noexcept { flag_->set.store(true, std::memory_order_relaxed); }

bool Termination::cancelled() const { return flag_fired(); }

double Termination::remaining() const {
  if (deadline_ == Clock::time_point::max()) return std::numeric_limits<double>::infinity();
  const double left = std::chrono::duration<double>(deadline_ - Clock::now()).count();
  return left > 0 ? left : 0.0;
}

}  // namespace dualasm
