// The executor (ground/io/executor.hpp) and virtual time (ground/clocked.hpp): each wake-up
// reached exactly in virtual time, paced by the target real-time rate, other handlers running
// between batches, and the wall clock's wake-ups at or after their time.
#include <gtest/gtest.h>

#include <chrono>
#include <vector>

#include "ground/clocked.hpp"
#include "ground/io/executor.hpp"

namespace ground::io {
namespace {

using std::chrono::steady_clock;

// Wakes at every multiple of `every` up to `last` (inclusive), and records each time it was
// advanced to.
struct Ticker : Clocked {
  Ticker(Micros every, Micros last) : every(every), last(last) {}
  Micros next_wakeup() const override { return next; }
  void advance_to(Micros t) override {
    seen.push_back(t);
    next = t + every;
  }
  bool done() const override { return next > last; }

  Micros every, last;
  Micros next = 0;
  std::vector<Micros> seen;
};

TEST(VirtualTime, StepsToEachWakeUpExactly) {
  Ticker c(250, 1000);
  VirtualTime vt(c);
  EXPECT_EQ(vt.next(), 0);
  EXPECT_TRUE(vt.step());
  EXPECT_EQ(vt.now(), 0);
  vt.run();
  // 0, 250, 500, 750, 1000: then next = 1250 > 1000, done.
  EXPECT_EQ(c.seen, (std::vector<Micros>{0, 250, 500, 750, 1000}));
  EXPECT_EQ(vt.now(), 1000);
  EXPECT_EQ(vt.next(), kNever);
  EXPECT_FALSE(vt.step());
}

TEST(VirtualTime, NoWakeUpNoStep) {
  struct Idle : Clocked {
    Micros next_wakeup() const override { return kNever; }
    void advance_to(Micros) override { ADD_FAILURE() << "advanced with no wake-up"; }
  } idle;
  VirtualTime vt(idle);
  EXPECT_FALSE(vt.step());
}

TEST(Executor, VirtualAsFastAsItComputesLetsOtherHandlersRunBetweenBatches) {
  asio::io_context io;
  // 10 000 wake-ups 1 ms apart: 10 s of virtual time, far more than one batch.
  Ticker c(1000, 9'999'000);
  Executor exec(io, c, Executor::Time::kVirtual);
  bool done = false;
  std::size_t seen_by_other = 0;
  exec.on_done = [&] { done = true; };
  exec.start();
  // Posted after the first batch: it runs before the last wake-up, as a signal's handler would.
  asio::post(io, [&] { seen_by_other = c.seen.size(); });
  const auto wall0 = steady_clock::now();
  io.run();
  EXPECT_TRUE(done);
  ASSERT_EQ(c.seen.size(), 10'000u);
  for (std::size_t i = 0; i < c.seen.size(); ++i)
    ASSERT_EQ(c.seen[i], static_cast<Micros>(i) * 1000);
  EXPECT_GT(seen_by_other, 0u);
  EXPECT_LT(seen_by_other, 10'000u);
  EXPECT_EQ(exec.now(), 9'999'000);
  // 10 s of virtual time in well under a second of wall time.
  EXPECT_LT(steady_clock::now() - wall0, std::chrono::seconds(1));
}

TEST(Executor, VirtualAtATargetRealTimeRate) {
  asio::io_context io;
  // 0 .. 200 ms every 10 ms at rate 4: 200 / 4 = 50 ms of wall time at the least, the times
  // still exactly the wake-ups.
  Ticker c(10'000, 200'000);
  std::vector<double> wall_ms;
  const auto wall0 = steady_clock::now();
  struct Timed : Clocked {
    Ticker& inner;
    std::vector<double>& wall_ms;
    steady_clock::time_point wall0;
    Timed(Ticker& i, std::vector<double>& w, steady_clock::time_point t0)
        : inner(i), wall_ms(w), wall0(t0) {}
    Micros next_wakeup() const override { return inner.next_wakeup(); }
    void advance_to(Micros t) override {
      wall_ms.push_back(
          std::chrono::duration<double, std::milli>(steady_clock::now() - wall0).count());
      inner.advance_to(t);
    }
    bool done() const override { return inner.done(); }
  } timed(c, wall_ms, wall0);
  Executor paced(io, timed, Executor::Time::kVirtual);
  paced.set_target_realtime_rate(4.0);
  EXPECT_EQ(paced.target_realtime_rate(), 4.0);
  paced.start();
  io.run();
  ASSERT_EQ(c.seen.size(), 21u);
  for (std::size_t i = 0; i < c.seen.size(); ++i)
    EXPECT_EQ(c.seen[i], static_cast<Micros>(i) * 10'000);
  // Wake-up i at virtual i * 10 ms is reached no sooner than i * 10 / 4 = 2.5 i ms of wall time.
  for (std::size_t i = 0; i < wall_ms.size(); ++i)
    EXPECT_GE(wall_ms[i], 2.5 * static_cast<double>(i) - 0.01) << i;
  EXPECT_GE(wall_ms.back(), 50.0 - 0.01);
  // A negative rate is "as fast as it computes".
  paced.set_target_realtime_rate(-1);
  EXPECT_EQ(paced.target_realtime_rate(), 0.0);
}

// Against the wall clock: wakes at a time it is told, and after an outside event at the new one.
struct Alarm : Clocked {
  Micros at = kNever;
  std::vector<Micros> woken;
  Micros next_wakeup() const override { return at; }
  void advance_to(Micros t) override {
    woken.push_back(t);
    at = kNever;
  }
};

TEST(Executor, WallClockWakesAtOrAfterTheWakeUpAndAfterAReschedule) {
  asio::io_context io;
  Alarm a;
  Executor exec(io, a, Executor::Time::kWall);
  const Micros t0 = exec.now();
  a.at = t0 + 30'000;  // 30 ms from now
  exec.start();
  // An outside event 5 ms in moves the wake-up earlier, to 10 ms: the executor must follow.
  asio::steady_timer event(io);
  event.expires_after(std::chrono::milliseconds(5));
  event.async_wait([&](const boost::system::error_code&) {
    a.at = t0 + 10'000;
    exec.reschedule();
  });
  io.run();  // returns once nothing waits (the alarm has no wake-up after it fired)
  ASSERT_EQ(a.woken.size(), 1u);
  EXPECT_GE(a.woken[0], t0 + 10'000);
  EXPECT_LT(a.woken[0], t0 + 30'000);
  EXPECT_GE(exec.now(), a.woken[0]);
}

TEST(Executor, WallClockStopsWakingWhenDoneOrStopped) {
  asio::io_context io;
  Ticker c(1'000, 3'000);  // 0, 1, 2, 3 ms on the executor's clock, then done
  Executor exec(io, c, Executor::Time::kWall);
  bool done = false;
  exec.on_done = [&] { done = true; };
  exec.start();
  io.run();
  EXPECT_TRUE(done);
  EXPECT_FALSE(exec.running());
  ASSERT_GE(c.seen.size(), 1u);
  // Each advance is at or after the wake-up it answers (the clock's reading, not the wake-up).
  Micros want = 0;
  for (Micros t : c.seen) {
    EXPECT_GE(t, want);
    want = t + 1'000;
  }

  Alarm a;
  a.at = 0;
  Executor stopped(io, a, Executor::Time::kWall);
  stopped.start();
  stopped.stop();
  io.restart();
  io.run();
  EXPECT_TRUE(a.woken.empty());
}

}  // namespace
}  // namespace ground::io
