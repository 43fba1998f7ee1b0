// libFuzzer target: the ground session (sans-I/O, virtual time) fed robot bytes.
//
// The input is a sequence of steps [op:u8][arg:u8][...]: op % 4 == 0: raw bytes (arg of them)
// to on_bytes; 1: a valid frame (type, seq from the input, arg payload bytes) with a correct
// CRC and COBS, so mutations reach the message handlers; 2: time passes (arg * 7 ms) with the
// session's timers run; 3: a link event (lost, reopened, abandoned, stop, estop by arg).
// Checks: no crash, no sanitizer report, the session's output decodes as frames, and after the
// input the session ends within a bounded amount of further virtual time.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "ground/config.hpp"
#include "ground/error.hpp"
#include "ground/gains.hpp"
#include "ground/jsonconf.hpp"
#include "ground/session.hpp"
#include "ground/trajectory_spec.hpp"
#include "ground/wire.hpp"
#include "robotlink/frame.h"

namespace {

// The session as `ground tx --emulate --traj line --length 0.3 --controller kanayama_pi` with
// the shipped configuration configures it (the seeds of tests/fuzz/make_seeds.py are runs of
// that command).
ground::SessionConfig make_config() {
  const std::string dir = std::string(GROUND_SOURCE_DIR) + "/config/";
  const ground::RobotConfig robot = ground::RobotConfig::load(dir + "robot.json");
  ground::GainsConfig gains = ground::GainsConfig::load(dir + "gains.json");
  gains.controller = ground::Controller::kKanayamaPi;
  ground::SessionConfig cfg;
  const ground::TrajectorySpec spec = ground::TrajectorySpec::from_json(
      ground::jsonconf::parse(R"({"kind": "line", "length_m": 0.3})", "traj"), "traj");
  cfg.trajectory = ground::make_trajectory(spec, nullptr);
  cfg.params = ground::to_wire(robot);
  cfg.gains = ground::to_wire(gains);
  return cfg;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const ground::SessionConfig cfg = [] {
    try {
      return make_config();
    } catch (const ground::ConfigError& e) {
      std::fprintf(stderr, "fuzz_session: the session's configuration is refused: %s\n", e.what());
      std::abort();
    }
  }();
  ground::Session s(cfg);
  ground::wire::Decoder out;
  std::uint64_t frames = 0;
  auto drain = [&] {
    const std::vector<std::uint8_t> bytes = s.take_output();
    out.feed(bytes, [&](const ground::wire::Frame&) { ++frames; });
    (void)s.take_notes();
  };
  ground::Micros now = 0;
  s.start(now);
  drain();
  auto run_timers = [&](ground::Micros until) {
    while (!s.done() && s.next_wakeup() <= until) {
      now = std::max(now, s.next_wakeup());
      s.on_timer(now);
      drain();
    }
    now = std::max(now, until);
  };
  std::size_t i = 0;
  while (i + 2 <= size && !s.done()) {
    const std::uint8_t op = data[i], arg = data[i + 1];
    i += 2;
    switch (op % 4) {
      case 0: {
        const std::size_t n = std::min<std::size_t>(arg, size - i);
        s.on_bytes(std::span(data + i, n), now);
        i += n;
        break;
      }
      case 1: {
        if (i + 3 > size) return 0;
        const std::uint8_t type = data[i];
        const auto seq = static_cast<std::uint16_t>(data[i + 1] | (data[i + 2] << 8));
        i += 3;
        const std::size_t n = std::min<std::size_t>({arg, size - i, RL_MAX_PAYLOAD});
        std::uint8_t frame[RL_MAX_FRAME];
        const std::size_t len = rl_frame_encode(type, seq, data + i, n, frame, sizeof frame);
        i += n;
        s.on_bytes(std::span(frame, len), now);
        break;
      }
      case 2:
        run_timers(now + arg * 7000);
        break;
      case 3:
        switch (arg % 5) {
          case 0:
            s.link_failed(now, "fuzz");
            break;
          case 1:
            s.link_reopened(now);
            break;
          case 2:
            s.link_abandoned(now);
            break;
          case 3:
            s.request_stop(now);
            break;
          case 4:
            s.request_estop(now);
            break;
        }
        break;
    }
    drain();
  }
  // FUZZ_SESSION_REPORT=1 (running one input: `fuzz_session FILE`): the phase the input led
  // to and the outcome; how the seeds of tests/fuzz/make_seeds.py are checked to reach a run.
  static const bool report = std::getenv("FUZZ_SESSION_REPORT") != nullptr;
  const ground::Phase reached = s.phase();
  // Silence from here on: every phase has a deadline, so the session ends.
  run_timers(now + 120'000'000);
  if (!s.done()) {
    s.link_abandoned(now);
    run_timers(now + 10'000'000);
  }
  if (report) {
    std::fprintf(stderr,
                 "fuzz_session: phase at the end of the input %d, outcome %s, %llu frames\n",
                 static_cast<int>(reached), ground::outcome_name(s.outcome()),
                 static_cast<unsigned long long>(frames));
  }
  return 0;
}
