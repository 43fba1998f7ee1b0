// Runs a ground::Session in real time over a Link on one io_context.
//
// The driver owns the link; its executor (executor.hpp, against the wall clock: steady_clock,
// microseconds since the driver was created) the clock and the timer; the session owns every
// protocol decision. Received bytes go to the session as they arrive; the session's output is
// written at once; the executor wakes the session at its next_wakeup(). When the session reports a
// lost link (or the transport reports a disconnect), the driver closes the port and tries to reopen
// the same spec with backoff for `reopen_for`; then tells the session link_reopened() or
// link_abandoned().
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "ground/clocked.hpp"
#include "ground/io/asio.hpp"
#include "ground/io/executor.hpp"
#include "ground/io/link.hpp"
#include "ground/runlog.hpp"
#include "ground/session.hpp"

namespace ground::io {

struct DriverOptions {
  std::string spec;  // port spec (see link.hpp)
  LinkOptions link;
  std::chrono::milliseconds reopen_for{5000};   // keep trying to reopen this long after a loss
  std::chrono::milliseconds status_every{200};  // on_status period
};

class SessionDriver : private Clocked {
 public:
  // Every byte sent (kTx) and received (kRx), with the driver's time [µs].
  using BytesHook = std::function<void(runlog::RecordKind, Micros, std::span<const std::uint8_t>)>;
  using NoteHook = std::function<void(const SessionNote&)>;
  using StatusHook = std::function<void(Micros)>;

  SessionDriver(asio::io_context& io, Session& session, DriverOptions options);
  ~SessionDriver() override;

  // Uses an already opened link (open errors are the caller's to report).
  void attach(std::unique_ptr<Link> link);
  // Starts the session; returns immediately. Run the io_context until done().
  void start();
  // Ctrl-C: the session's request_stop / request_estop, now.
  void request_stop();
  void request_estop();
  bool done() const override { return finished_; }
  Micros now() const { return exec_.now(); }

  BytesHook on_bytes;
  NoteHook on_note;
  StatusHook on_status;
  std::function<void()> on_done;  // once, after the last bytes were written

  std::uint64_t reopen_attempts() const { return reopen_attempts_; }

 private:
  // Clocked: the session's timers, while the driver wants them.
  Micros next_wakeup() const override;
  void advance_to(Micros t) override;

  void read_loop();
  void pump();  // session output -> link, notes -> hook, timer -> next wake-up
  void arm_timer();
  void disarm_timer();
  void status_tick();
  void lost(const std::string& why);
  void try_reopen();
  void finish();

  asio::io_context& io_;
  Session& session_;
  DriverOptions opt_;
  std::unique_ptr<Link> link_;
  Executor exec_;
  bool timer_armed_ = false;  // the session's next_wakeup() is waited for
  asio::steady_timer status_timer_;
  asio::steady_timer reopen_timer_;
  std::vector<std::uint8_t> rx_buf_;
  std::shared_ptr<bool> alive_;
  std::uint64_t link_generation_ = 0;  // bumps on every (re)open; stale handlers ignore themselves
  bool finished_ = false;
  bool reopening_ = false;
  std::size_t writes_in_flight_ = 0;
  Micros reopen_deadline_ = 0;
  // Within one outage: lost, reopened, and the robot has not answered HELLO since. A loss in
  // an outage keeps its reopen deadline (--reopen-for counts from the first loss).
  bool outage_ = false;
  std::chrono::milliseconds backoff_{100};
  std::uint64_t reopen_attempts_ = 0;
};

}  // namespace ground::io
