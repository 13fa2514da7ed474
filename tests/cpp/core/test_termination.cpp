// Termination: the budget, the latched stop flag, parent/child propagation, threads.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <limits>
#include <thread>
#include <vector>

#include "dualasm/core/errors.h"
#include "dualasm/core/termination.h"

using dualasm::Status;
using dualasm::Termination;

TEST(Termination, WithoutBudgetRunsUntilCancelled) {
  Termination t;
  EXPECT_FALSE(t.should_stop());
  EXPECT_EQ(t.reason(), Status::Success);
  EXPECT_TRUE(std::isinf(t.remaining()));
  t.cancel();
  EXPECT_TRUE(t.should_stop());
  EXPECT_EQ(t.reason(), Status::Cancelled);
}

TEST(Termination, BudgetRunsOut) {
  Termination t(0.02);
  EXPECT_FALSE(t.should_stop());
  EXPECT_LE(t.remaining(), 0.02);
  std::this_thread::sleep_for(std::chrono::milliseconds(40));
  EXPECT_EQ(t.reason(), Status::Timeout);
  EXPECT_EQ(t.remaining(), 0.0);
  EXPECT_EQ(Termination(0.0).reason(), Status::Timeout);
}

TEST(Termination, InfiniteBudgetIsNone) {
  Termination t(std::numeric_limits<double>::infinity());
  EXPECT_EQ(t.deadline(), Termination::Clock::time_point::max());
  EXPECT_FALSE(t.should_stop());
}

TEST(Termination, RejectsNegativeAndNanBudgets) {
  EXPECT_THROW(Termination(-1.0), dualasm::InputError);
  EXPECT_THROW(Termination(std::nan("")), dualasm::InputError);
  EXPECT_THROW(Termination().within(-0.5), dualasm::InputError);
}

TEST(Termination, StopCallbackIsLatched) {
  int calls = 0;
  Termination t(10.0, [&calls] { return ++calls >= 3; });
  EXPECT_FALSE(t.should_stop());
  EXPECT_FALSE(t.should_stop());
  EXPECT_TRUE(t.should_stop());
  EXPECT_TRUE(t.should_stop());
  EXPECT_EQ(calls, 3);  // latched: not asked again
}

TEST(Termination, ChildFollowsParentNotTheOtherWay) {
  Termination parent(10.0);
  Termination child = parent.within(5.0);
  EXPECT_LE(child.remaining(), 5.0);
  EXPECT_LE(parent.within(100.0).deadline(), parent.deadline());  // never longer than the parent
  child.cancel();
  EXPECT_TRUE(child.should_stop());
  EXPECT_FALSE(parent.should_stop());
  Termination other = parent.with_stop([] { return false; });
  parent.cancel();
  EXPECT_EQ(other.reason(), Status::Cancelled);
}

TEST(Termination, CopiesShareTheFlag) {
  Termination a(10.0);
  Termination b = a;
  b.cancel();
  EXPECT_TRUE(a.cancelled());
}

TEST(Termination, CancelFromAnotherThreadStopsWorkers) {
  Termination t;
  std::atomic<int> stopped{0};
  std::vector<std::thread> workers;
  for (int i = 0; i < 4; ++i)
    workers.emplace_back([&] {
      while (!t.should_stop()) std::this_thread::yield();
      ++stopped;
    });
  t.cancel();
  for (auto& w : workers) w.join();
  EXPECT_EQ(stopped.load(), 4);
}

TEST(Status, NamesRoundTrip) {
  for (Status s : {Status::Success, Status::Infeasible, Status::Timeout, Status::Cancelled,
                   Status::InvalidStart, Status::InvalidGoal})
    EXPECT_EQ(dualasm::status_from_string(dualasm::to_string(s)), s);
  EXPECT_STREQ(dualasm::to_string(Status::Success), "success");
  EXPECT_THROW(dualasm::status_from_string("solved"), dualasm::InputError);
}
