#include "ground/io/emu_server.hpp"

namespace ground::io {

EmuServer::EmuServer(asio::io_context& io, const emu::Scenario& scenario)
    : io_(io),
      robot_(scenario),
      up_(scenario.uplink, scenario.seed * 2654435761u + 1),
      down_(scenario.downlink, scenario.seed * 2654435761u + 2),
      timer_(io),
      epoch_(std::chrono::steady_clock::now()),
      rx_buf_(1024),
      alive_(std::make_shared<bool>(true)) {}

EmuServer::~EmuServer() {
  *alive_ = false;
  stop();
}

emu::Micros EmuServer::now_us() const {
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now() - epoch_).count();
}

void EmuServer::start() {
  if (running_) return;
  running_ = true;
  epoch_ = std::chrono::steady_clock::now();
  next_tick_ = epoch_;
  tick();
}

void EmuServer::stop() {
  running_ = false;
  timer_.cancel();
  if (link_) link_->close();
  link_.reset();
}

void EmuServer::serve(std::unique_ptr<Link> link) {
  if (link_) link_->close();
  link_ = std::move(link);
  ++generation_;
  ++stats_.clients;
  read_loop();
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
    up_.send(std::span<const std::uint8_t>(rx_buf_.data(), n), now_us());
    read_loop();
  });
}

void EmuServer::tick() {
  if (!running_) return;
  const emu::Micros now = now_us();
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
  std::vector<std::uint8_t> buf;
  while (virtual_us_ <= now) {
    buf.clear();
    if (up_.receive(virtual_us_, buf) > 0) robot_.deliver(buf);
    robot_.step(virtual_us_);
    if (robot_.has_tx()) down_.send(robot_.take_tx(), virtual_us_);
    if (on_truth && virtual_us_ >= next_truth_us_) {
      on_truth(robot_.truth());
      next_truth_us_ = virtual_us_ + 10'000;
    }
    ++stats_.steps;
    virtual_us_ += emu::EmuRobot::kPlantPeriodUs;
  }
  buf.clear();
  down_.receive(now, buf);
  if (!buf.empty() && link_) {
    stats_.tx_bytes += buf.size();
    const std::uint64_t gen = generation_;
    link_->async_write(buf, [this, gen, alive = alive_](std::error_code ec, std::size_t) {
      if (!*alive || gen != generation_ || !ec || ec == std::errc::operation_canceled) return;
      link_.reset();
      ++generation_;
      if (on_client_gone) on_client_gone(ec);
    });
  }
  next_tick_ += std::chrono::milliseconds(1);
  const auto wall = std::chrono::steady_clock::now();
  if (next_tick_ < wall - std::chrono::milliseconds(100)) next_tick_ = wall;
  timer_.expires_at(next_tick_);
  timer_.async_wait([this, alive = alive_](const boost::system::error_code& ec) {
    if (!*alive || ec) return;
    tick();
  });
}

}  // namespace ground::io
