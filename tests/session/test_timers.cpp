// The session's timer table (include/ground/session/timers.hpp): set, stop, expired, and the
// earliest live deadline.
#include <gtest/gtest.h>

#include "ground/session/timers.hpp"

using namespace ground;
using namespace ground::detail;

TEST(TimerTable, StartsWithNothingSet) {
  const TimerTable t;
  for (std::size_t i = 0; i < kTimerCount; ++i) {
    EXPECT_FALSE(t.get(static_cast<Timer>(i)));
    EXPECT_FALSE(t.expired(static_cast<Timer>(i), kNever));
  }
  EXPECT_FALSE(t.next([](Timer) { return true; }));
}

TEST(TimerTable, ExpiredAtAndAfterItsDeadline) {
  TimerTable t;
  t.set(Timer::kRetry, 300);
  EXPECT_EQ(t.get(Timer::kRetry), 300);
  EXPECT_FALSE(t.expired(Timer::kRetry, 299));
  EXPECT_TRUE(t.expired(Timer::kRetry, 300));
  EXPECT_TRUE(t.expired(Timer::kRetry, 301));
  t.stop(Timer::kRetry);
  EXPECT_FALSE(t.expired(Timer::kRetry, 301));
  // Setting from an optional: empty stops it.
  t.set(Timer::kTopUp, std::optional<Micros>(50));
  EXPECT_EQ(t.get(Timer::kTopUp), 50);
  t.set(Timer::kTopUp, std::optional<Micros>());
  EXPECT_FALSE(t.get(Timer::kTopUp));
}

TEST(TimerTable, NextIsTheEarliestLiveOne) {
  TimerTable t;
  t.set(Timer::kHeartbeat, 100);
  t.set(Timer::kPing, 40);
  t.set(Timer::kStopTimeout, 70);
  EXPECT_EQ(t.next([](Timer) { return true; }), 40);
  // The PING does not count (say, before the HELLO_ACK): the stop timeout is next.
  EXPECT_EQ(t.next([](Timer x) { return x != Timer::kPing; }), 70);
  EXPECT_FALSE(t.next([](Timer) { return false; }));
  t.stop(Timer::kPing);
  EXPECT_EQ(t.next([](Timer) { return true; }), 70);
  // A deadline in the past is still the earliest (the caller decides how soon to wake).
  t.set(Timer::kRetry, -5);
  EXPECT_EQ(t.next([](Timer) { return true; }), -5);
}
