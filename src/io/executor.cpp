#include "ground/io/executor.hpp"

namespace ground::io {
namespace {

// Wake-ups per handler in virtual time at full speed: a few milliseconds of CPU, so a Ctrl-C
// is seen within that.
constexpr int kBatch = 1000;

}  // namespace

Executor::Executor(asio::io_context& io, Clocked& clocked, Time time)
    : io_(io),
      clocked_(clocked),
      time_(time),
      virtual_(clocked),
      timer_(io),
      epoch_(std::chrono::steady_clock::now()),
      alive_(std::make_shared<bool>(true)) {}

Executor::~Executor() {
  *alive_ = false;
  timer_.cancel();
}

Micros Executor::now() const {
  if (time_ == Time::kVirtual) return virtual_.now();
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now() -
                                                               epoch_)
      .count();
}

void Executor::start() {
  if (running_) return;
  running_ = true;
  if (time_ == Time::kVirtual) {
    epoch_ = std::chrono::steady_clock::now();
    t0_ = virtual_.next();
  }
  reschedule();
}

void Executor::stop() {
  running_ = false;
  armed_ = false;
  timer_.cancel();
}

void Executor::reschedule() {
  if (!running_) return;
  if (time_ == Time::kWall) {
    arm_wall();
  } else if (!posted_) {
    posted_ = true;
    asio::post(io_, [this, alive = alive_] {
      if (!*alive) return;
      posted_ = false;
      run_virtual();
    });
  }
}

void Executor::run_virtual() {
  for (int n = 0; n < kBatch; ++n) {
    if (!running_) return;
    const Micros t = virtual_.next();
    if (t == kNever) {
      if (clocked_.done()) finish();
      return;  // idle until reschedule()
    }
    if (rate_ > 0) {
      const auto due =
          epoch_ +
          std::chrono::duration_cast<std::chrono::steady_clock::duration>(
              std::chrono::duration<double, std::micro>(static_cast<double>(t - t0_) / rate_));
      if (std::chrono::steady_clock::now() < due) {
        posted_ = true;
        timer_.expires_at(due);
        timer_.async_wait([this, alive = alive_](const boost::system::error_code& ec) {
          if (!*alive) return;
          posted_ = false;
          if (!ec) run_virtual();
        });
        return;
      }
    }
    virtual_.step();
  }
  reschedule();
}

void Executor::arm_wall() {
  if (clocked_.done()) {
    finish();
    return;
  }
  const Micros t = clocked_.next_wakeup();
  if (t == kNever) {
    armed_ = false;
    timer_.cancel();
    return;
  }
  if (armed_ && armed_at_ == t) return;
  armed_ = true;
  armed_at_ = t;
  timer_.expires_at(epoch_ + std::chrono::microseconds(t));
  timer_.async_wait([this, alive = alive_](const boost::system::error_code& ec) {
    if (!*alive || ec) return;
    armed_ = false;
    if (!running_) return;
    clocked_.advance_to(now());
    reschedule();
  });
}

void Executor::finish() {
  stop();
  if (on_done) {
    auto done = std::move(on_done);
    on_done = nullptr;
    done();
  }
}

}  // namespace ground::io
