#include "ground/emu_rt/emu_server.hpp"

namespace ground::emu_rt {

EmuServer::EmuServer(io::asio::io_context& io, const emu::Scenario& scenario)
    : robot_(scenario),
      linked_(robot_, scenario),
      exec_(io, *this, io::Executor::Time::kWall),
      rx_buf_(1024),
      alive_(std::make_shared<bool>(true)) {}

EmuServer::~EmuServer() {
  *alive_ = false;
  stop();
}

void EmuServer::start() {
  if (running_) return;
  running_ = true;
  // The plant's clock starts now (the executor's ran since construction): the first step is
  // at the current millisecond, not a catch-up from 0.
  const Micros now = exec_.now();
  virtual_us_ = now - now % emu::EmuRobot::kPlantPeriodUs;
  exec_.start();
}

void EmuServer::stop() {
  running_ = false;
  exec_.stop();
  if (link_) link_->close();
  link_.reset();
}

bool EmuServer::serve(std::unique_ptr<io::Link> link) {
  if (link_) {
    // One robot, one ground: a second client would take the session over.
    ++stats_.refused;
    link->close();
    return false;
  }
  link_ = std::move(link);
  ++generation_;
  ++stats_.clients;
  read_loop();
  return true;
}

void EmuServer::read_loop() {
  if (!link_) return;
  const std::uint64_t gen = generation_;
  link_->async_read_some(rx_buf_, [this, gen, alive = alive_](std::error_code ec, std::size_t n) {
    if (!*alive || gen != generation_) return;
    if (ec) {
      if (ec == std::errc::operation_canceled) return;
      link_.reset();
      ++generation_;
      if (on_client_gone) on_client_gone(ec);
      return;
    }
    stats_.rx_bytes += n;
    if (on_link_bytes) on_link_bytes(true, exec_.now(), std::span(rx_buf_.data(), n));
    linked_.send(std::span<const std::uint8_t>(rx_buf_.data(), n), exec_.now());
    read_loop();
  });
}

void EmuServer::advance_to(Micros now) {
  if (now - virtual_us_ > 2'000'000) {
    // The process was stopped for long (Ctrl-Z, swapped): do not replay it all. Shorter
    // stalls (a loaded host deschedules us for tens or hundreds of ms) are replayed below:
    // skipping them froze the plant while the firmware's clock jumped, which the controller
    // saw as a jump of the reference (a 0.2 s stall at 0.25 m/s: an 11 mm error spike).
    // Replaying 2 s costs about a millisecond of CPU and keeps plant and firmware
    // consistent; the ground only sees the link delayed, and a stall longer than the
    // firmware's watchdog stops the robot as a real link stall would.
    stats_.skipped_ms += static_cast<std::uint64_t>((now - virtual_us_) / 1000);
    virtual_us_ = now - now % emu::EmuRobot::kPlantPeriodUs;
  } else if (now - virtual_us_ > 5'000) {
    ++stats_.late_ticks;
  }
  while (virtual_us_ <= now) {
    linked_.step(virtual_us_);
    linked_.sample_truth(virtual_us_, on_truth);
    ++stats_.steps;
    virtual_us_ += emu::EmuRobot::kPlantPeriodUs;
  }
  std::vector<std::uint8_t> buf;
  linked_.receive(now, buf);
  if (!buf.empty() && link_) {
    stats_.tx_bytes += buf.size();
    if (on_link_bytes) on_link_bytes(false, now, buf);
    const std::uint64_t gen = generation_;
    link_->async_write(buf, [this, gen, alive = alive_](std::error_code ec, std::size_t) {
      if (!*alive || gen != generation_ || !ec || ec == std::errc::operation_canceled) return;
      link_.reset();
      ++generation_;
      if (on_client_gone) on_client_gone(ec);
    });
  }
}

}  // namespace ground::emu_rt
