// Synthetic run logs made with the real codec (ground::wire) and the real log format
// (ground::runlog): for the analysis tests, whose expected numbers are worked out by hand, and
// for the replay benchmark (a one-hour run). Header-only, shared by tests/replay and tests/bench.
//
// The run: the controlled point C follows a straight line along +x at speed_mps; the reference
// is streamed lead_samples ahead of the telemetry in SETPOINTS of 5; telemetry every
// telemetry_ms while RUNNING puts C exactly on the reference in x and offset_m(t) beside it in y
// (heading 0, so C = A + (L, 0)); a PING every second is answered after rtt_ms(k).
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <random>
#include <vector>

#include <nlohmann/json.hpp>

#include "ground/runlog.hpp"
#include "ground/wire.hpp"

namespace ground::testing {

// Builds a log in memory: a header, then TX/RX/NOTE records. RX frames are written in 1 to 3
// records of random sizes at the same time (a frame spanning reads, as a real port delivers).
class LogBuilder {
 public:
  explicit LogBuilder(const nlohmann::json& header, std::uint32_t seed = 1) : rng_(seed) {
    runlog::append_header(bytes, header);
  }

  void tx(std::uint64_t t_us, const wire::Message& m) {
    std::vector<std::uint8_t> frame;
    wire::encode(m, tx_seq_++, frame);
    runlog::append_record(bytes, runlog::RecordKind::kTx, t_us, frame);
  }
  // seq_skip: leave this many header sequence numbers out before the frame (lost frames).
  void rx(std::uint64_t t_us, const wire::Message& m, unsigned seq_skip = 0) {
    rx_seq_ = static_cast<std::uint16_t>(rx_seq_ + seq_skip);
    std::vector<std::uint8_t> frame;
    wire::encode(m, rx_seq_++, frame);
    rx_raw(t_us, frame);
  }
  void rx_raw(std::uint64_t t_us, std::span<const std::uint8_t> data) {
    std::size_t at = 0;
    while (at < data.size()) {
      const std::size_t left = data.size() - at;
      const std::size_t n =
          left <= 8 ? left : std::uniform_int_distribution<std::size_t>(1, left)(rng_);
      runlog::append_record(bytes, runlog::RecordKind::kRx, t_us, data.subspan(at, n));
      at += n;
    }
  }
  void note(std::uint64_t t_us, const nlohmann::json& j) {
    const std::string text = j.dump();
    runlog::append_record(
        bytes, runlog::RecordKind::kNote, t_us,
        std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
  }

  std::vector<std::uint8_t> bytes;

 private:
  std::mt19937 rng_;
  std::uint16_t tx_seq_ = 0, rx_seq_ = 0;
};

struct LineRun {
  double duration_s = 10.0;         // [s] reference length: samples 0 .. duration / period
  std::uint16_t period_ms = 20;     // [ms] setpoint period
  std::uint16_t telemetry_ms = 20;  // [ms]
  double telemetry_end_s = 9.98;    // [s] last RUNNING telemetry (trajectory time)
  double speed_mps = 0.1;           // [m/s]
  float lookahead_m = 0.125f;       // L [m] (exact in binary32)
  float alpha2 = 0.12f, eta = 0.12f, phi = 0.48f;  // H2 gains: g211 = 1, G222 = 4 I
  std::function<double(double t)> offset_m = [](double) { return 0.01; };  // C - p_r in y [m]
  std::function<bool(std::size_t j)> saturated = [](std::size_t) { return false; };
  std::function<double(std::size_t j)> volts_right = [](std::size_t) { return 1.0; };
  std::function<double(std::size_t k)> rtt_ms = [](std::size_t) { return 5.0; };  // PING k
  std::size_t skip_seq_at = SIZE_MAX;  // telemetry frame j after which one seq is lost
  std::size_t resend_from = SIZE_MAX;  // SETPOINTS starting here are sent twice
  std::size_t ready_frames = 5;        // READY telemetry before START
  std::uint64_t t0_us = 1'000'000;     // host time of the first record [µs]
  std::uint32_t seed = 1;
};

inline nlohmann::json line_header(const LineRun& r) {
  return {{"tool", "ground"},
          {"tool_version", "test"},
          {"command_line", {"synth"}},
          {"port", "synthetic"},
          {"wall_clock_start", "2026-01-01T00:00:00Z"},
          {"monotonic_start_us", r.t0_us},
          {"trajectory", {{"kind", "line"}}},
          {"trajectory_text", "synthetic line"},
          {"session", {{"settle_s", 2.0}, {"period_ms", r.period_ms}}},
          {"gains", {{"controller", "h2"}}}};
}

// The whole run as log bytes.
inline std::vector<std::uint8_t> synth_line_run(const LineRun& r) {
  LogBuilder b(line_header(r), r.seed);
  const double h = r.period_ms / 1000.0;
  const auto samples = static_cast<std::size_t>(std::llround(r.duration_s / h)) + 1;
  auto sample = [&](std::size_t k) {
    const double x = r.speed_mps * h * static_cast<double>(k);
    return wire::Setpoint{x, 0.0, r.speed_mps, 0.0, 0.0, 0.0};
  };
  std::uint64_t t = r.t0_us;
  b.tx(t, wire::Hello{});
  b.rx(t += 1000, wire::HelloAck{});
  wire::SetParams params;
  params.raw.lookahead_m = r.lookahead_m;
  params.raw.telemetry_period_ms = r.telemetry_ms;
  b.tx(t += 1000, params);
  wire::SetGains gains;
  gains.raw.controller = RL_CTRL_H2;
  gains.raw.h2_alpha2 = r.alpha2;
  gains.raw.h2_eta = r.eta;
  gains.raw.h2_phi11 = r.phi;
  gains.raw.h2_phi12 = 0.0f;
  gains.raw.h2_phi22 = r.phi;
  b.tx(t += 1000, gains);

  std::size_t sent = 0;  // samples [0, sent) streamed
  // Full batches of 5 as the lead requires them; the last batch may be shorter.
  auto stream_to = [&](std::size_t upto) {
    upto = std::min(upto, samples);
    while (sent < upto && (upto - sent >= 5 || upto == samples)) {
      wire::Setpoints sp;
      sp.first_index = static_cast<std::uint32_t>(sent);
      sp.period_ms = r.period_ms;
      for (std::size_t k = sent; k < std::min(upto, sent + 5); ++k) sp.samples.push_back(sample(k));
      sp.end = sent + sp.samples.size() == samples;
      b.tx(t, sp);
      if (sent >= r.resend_from && sent < r.resend_from + 5) b.tx(t, sp);  // a go-back resend
      sent += sp.samples.size();
    }
  };
  const std::size_t lead = 25;  // samples streamed ahead of the robot (0.5 s at 20 ms)
  wire::Telemetry tm;
  tm.state = RL_ST_READY;
  for (std::size_t i = 0; i < r.ready_frames; ++i) {
    stream_to(lead);
    b.rx(t += r.telemetry_ms * 1000u, tm);
  }
  b.tx(t += 1000, wire::Start{100});
  b.rx(t, wire::Event{RL_EV_STARTED, 0, 0, 0.0});

  const std::uint64_t run_us = t + 100'000;  // trajectory time 0 on the host clock
  const auto frames =
      static_cast<std::size_t>(std::llround(r.telemetry_end_s * 1000.0 / r.telemetry_ms)) + 1;
  std::size_t ping = 0;
  for (std::size_t j = 0; j < frames; ++j) {
    const double tt = static_cast<double>(j) * r.telemetry_ms / 1000.0;
    t = run_us + static_cast<std::uint64_t>(j) * r.telemetry_ms * 1000u;
    stream_to(static_cast<std::size_t>(tt / h) + lead);
    const double e = r.offset_m(tt);
    tm = wire::Telemetry{};
    tm.robot_time_s = tt + 1.0;
    tm.traj_time_s = tt;
    tm.x = r.speed_mps * tt - r.lookahead_m;
    tm.y = e;
    tm.v = r.speed_mps;
    tm.volts_left = 1.5;
    tm.volts_right = r.volts_right(j);
    tm.err_y = e;
    tm.state = RL_ST_RUNNING;
    tm.flags = static_cast<std::uint16_t>(RL_TF_PARAMS_OK | RL_TF_GAINS_OK |
                                          (r.saturated(j) ? RL_TF_SATURATED : 0u));
    tm.next_index = static_cast<std::uint32_t>(tt / h) + 1;
    b.rx(t, tm, r.skip_seq_at != SIZE_MAX && j == r.skip_seq_at + 1 ? 1u : 0u);
    if (j > 0 && (j * r.telemetry_ms) % 1000 == 0) {
      // PING now, PONG after rtt_ms (it arrives before the next telemetry when rtt < period).
      b.tx(t + 1000, wire::Ping{static_cast<std::uint32_t>(ping + 1), 0});
      const auto rtt_us = static_cast<std::uint64_t>(std::llround(r.rtt_ms(ping) * 1000.0));
      b.rx(t + 1000 + rtt_us, wire::Pong{static_cast<std::uint32_t>(ping + 1), 0, 0, 0});
      ++ping;
    }
  }
  stream_to(samples);
  t += r.telemetry_ms * 1000u;
  b.rx(t, wire::Event{RL_EV_TRAJ_DONE, 0, 0, 0.0});
  tm.state = RL_ST_STOPPED;
  tm.flags = RL_TF_TRAJ_DONE;
  b.rx(t += r.telemetry_ms * 1000u, tm);
  b.note(t, {{"level", "info"}, {"text", "synthetic run done"}});
  return b.bytes;
}

}  // namespace ground::testing
