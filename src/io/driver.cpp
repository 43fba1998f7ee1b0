#include "ground/io/driver.hpp"

#include <algorithm>

#include <fmt/core.h>

namespace ground::io {

SessionDriver::SessionDriver(asio::io_context& io, Session& session, DriverOptions options)
    : io_(io),
      session_(session),
      opt_(std::move(options)),
      exec_(io, *this, Executor::Time::kWall),
      status_timer_(io),
      reopen_timer_(io),
      rx_buf_(4096),
      alive_(std::make_shared<bool>(true)) {}

SessionDriver::~SessionDriver() {
  *alive_ = false;
  exec_.stop();
  status_timer_.cancel();
  reopen_timer_.cancel();
  if (link_) link_->close();
}

void SessionDriver::attach(std::unique_ptr<Link> link) {
  link_ = std::move(link);
  ++link_generation_;
}

void SessionDriver::start() {
  exec_.start();
  session_.start(now());
  read_loop();
  pump();
  if (on_status) status_tick();
}

void SessionDriver::status_tick() {
  status_timer_.expires_after(opt_.status_every);
  status_timer_.async_wait([this, alive = alive_](const boost::system::error_code& ec) {
    if (!*alive || ec || finished_) return;
    on_status(now());
    status_tick();
  });
}

void SessionDriver::request_stop() {
  if (finished_) return;
  session_.request_stop(now());
  pump();
}

void SessionDriver::request_estop() {
  if (finished_) return;
  session_.request_estop(now());
  pump();
}

void SessionDriver::read_loop() {
  if (!link_) return;
  const std::uint64_t gen = link_generation_;
  link_->async_read_some(rx_buf_, [this, gen, alive = alive_](std::error_code ec, std::size_t n) {
    if (!*alive || gen != link_generation_ || finished_) return;
    const Micros t = now();
    if (ec) {
      if (ec == std::errc::operation_canceled) return;
      lost(is_disconnect(ec) ? fmt::format("{} (port closed or device gone)", ec.message())
                             : ec.message());
      return;
    }
    const std::span<const std::uint8_t> data(rx_buf_.data(), n);
    if (on_bytes) on_bytes(runlog::RecordKind::kRx, t, data);
    session_.on_bytes(data, t);
    pump();
    read_loop();
  });
}

void SessionDriver::pump() {
  const Micros t = now();
  if (link_) {
    std::vector<std::uint8_t> out = session_.take_output();
    if (!out.empty()) {
      if (on_bytes) on_bytes(runlog::RecordKind::kTx, t, out);
      ++writes_in_flight_;
      const std::uint64_t gen = link_generation_;
      link_->async_write(out, [this, gen, alive = alive_](std::error_code ec, std::size_t) {
        if (!*alive) return;
        if (gen == link_generation_) --writes_in_flight_;
        if (ec && gen == link_generation_ && !finished_ && ec != std::errc::operation_canceled) {
          lost(ec.message());
          return;
        }
        if (finished_ && writes_in_flight_ == 0 && on_done) {
          auto done = std::move(on_done);
          on_done = nullptr;
          done();
        }
      });
    }
  } else {
    (void)session_.take_output();  // no link: nothing can be sent (the session knows it is lost)
  }
  if (on_note) {
    for (const SessionNote& n : session_.take_notes()) on_note(n);
  }
  if (session_.done()) {
    finish();
    return;
  }
  if (outage_ && session_.phase() != Phase::kHello && session_.phase() != Phase::kLinkLost)
    outage_ = false;  // the robot answered on the reopened link
  if (session_.phase() == Phase::kLinkLost && !reopening_) {
    lost("");
    return;
  }
  arm_timer();
}

Micros SessionDriver::next_wakeup() const {
  return timer_armed_ ? session_.next_wakeup() : kNever;
}

void SessionDriver::advance_to(Micros t) {
  if (finished_) return;
  session_.on_timer(t);
  pump();
}

void SessionDriver::arm_timer() {
  timer_armed_ = true;
  exec_.reschedule();
}

void SessionDriver::disarm_timer() {
  timer_armed_ = false;
  exec_.reschedule();
}

void SessionDriver::lost(const std::string& why) {
  if (finished_ || reopening_) return;
  if (!why.empty()) session_.link_failed(now(), why);
  if (on_note) {
    for (const SessionNote& n : session_.take_notes()) on_note(n);
  }
  if (link_) link_->close();
  link_.reset();
  ++link_generation_;
  writes_in_flight_ = 0;
  reopening_ = true;
  if (!outage_) {
    outage_ = true;
    reopen_deadline_ =
        now() + std::chrono::duration_cast<std::chrono::microseconds>(opt_.reopen_for).count();
    backoff_ = std::chrono::milliseconds(100);
  }
  disarm_timer();
  try_reopen();
}

void SessionDriver::try_reopen() {
  if (finished_) return;
  if (now() >= reopen_deadline_) {
    reopening_ = false;
    session_.link_abandoned(now());
    pump();
    return;
  }
  reopen_timer_.expires_after(backoff_);
  reopen_timer_.async_wait([this, alive = alive_](const boost::system::error_code& ec) {
    if (!*alive || ec || finished_) return;
    ++reopen_attempts_;
    async_open_link(
        io_, opt_.spec, opt_.link,
        [this, alive](std::error_code oec, std::string why, std::unique_ptr<Link> link) {
          if (!*alive || finished_) return;
          if (oec || !link) {
            if (on_note) {
              on_note(SessionNote{now(), SessionNote::Level::kWarn,
                                  fmt::format("reopen {} failed: {}", opt_.spec, why)});
            }
            backoff_ = std::min(backoff_ * 2, std::chrono::milliseconds(2000));
            try_reopen();
            return;
          }
          attach(std::move(link));
          reopening_ = false;
          session_.link_reopened(now());
          read_loop();
          pump();
        });
  });
}

void SessionDriver::finish() {
  if (finished_) return;
  finished_ = true;
  exec_.stop();
  status_timer_.cancel();
  reopen_timer_.cancel();
  if (writes_in_flight_ == 0 && on_done) {
    auto done = std::move(on_done);
    on_done = nullptr;
    done();
  }
}

}  // namespace ground::io
