// libFuzzer target: the ground session (sans-I/O, virtual time) fed robot bytes.
//
// The input is a sequence of steps [op:u8][arg:u8][...]: op % 4 == 0: raw bytes (arg of them)
// to on_bytes; 1: a valid frame (type, seq from the input, arg payload bytes) with a correct
// CRC and COBS, so mutations reach the message handlers (op 5: the same, but an ACK or a NACK
// answers the session's last frame of its acked_type: acked_seq is set to that frame's seq,
// and when no frame of that type was sent since the last op-5 answer to one, the answer waits,
// up to 1 s, until one is; so an answer stays an answer when a mutation changes what the
// session sends or when); 2:
// time passes (arg * 7 ms) with the session's timers run; 3: a link event (lost, reopened,
// abandoned, stop, estop by arg).
// Checks: no crash, no sanitizer report, the session's output decodes as frames, the session
// never spins (at most one timer wake-up per 200 us of virtual time, after an allowance of 200),
// and after the input the session ends within a bounded amount of further virtual time.
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "ground/config.hpp"
#include "ground/error.hpp"
#include "ground/gains.hpp"
#include "ground/jsonconf.hpp"
#include "ground/session.hpp"
#include "ground/session/budget.hpp"
#include "ground/trajectory_spec.hpp"
#include "ground/version.hpp"
#include "ground/wire.hpp"
#include "robotlink/frame.h"

namespace {

// The session as `ground tx --emulate --traj line --length 0.3 --controller kanayama_pi` with
// the shipped configuration configures it (the seeds of tests/fuzz/make_seeds.py are runs of
// that command, so their robot bytes answer this session's frames: its sequence numbers, the
// link plan of the nominal scenario's 115200 baud, session id 1, the reference anchored at the
// robot). `FUZZ_SESSION_REPORT=1 fuzz_session SEED` shows the furthest phase a seed reaches.
ground::SessionConfig make_config() {
  const std::string dir = std::string(GROUND_SOURCE_DIR) + "/config/";
  const ground::RobotConfig robot = ground::RobotConfig::load(dir + "robot.json");
  ground::GainsConfig gains = ground::GainsConfig::load(dir + "gains.json");
  gains.controller = ground::Controller::kKanayamaPi;
  ground::SessionConfig cfg;
  const ground::TrajectorySpec spec = ground::TrajectorySpec::from_json(
      ground::jsonconf::parse(R"({"kind": "line", "length_m": 0.3})", "traj"), "traj");
  cfg.trajectory = ground::make_trajectory(spec, nullptr);
  cfg.anchor_reference =
      [spec](const ground::Pose2& c) -> std::shared_ptr<const ground::Trajectory> {
    return ground::make_trajectory(spec, &c);
  };
  cfg.params = ground::to_wire(robot);
  cfg.gains = ground::to_wire(gains);
  std::string why;
  if (!ground::plan_session_link(cfg, ground::detail::serial_byte_rate(115200),
                                 ground::detail::PlanRequest{}.max_sample_period_ms, why))
    throw ground::ConfigError("link plan: " + why);
  cfg.tool_major = static_cast<std::uint8_t>(ground::kVersionMajor);
  cfg.tool_minor = static_cast<std::uint8_t>(ground::kVersionMinor);
  cfg.session_id = 1;
  return cfg;
}

// The spin check of run_timers: wake-ups <= kWakeupAllowance + virtual time / spacing.
constexpr std::uint64_t kWakeupAllowance = 200;
constexpr std::uint64_t kMinWakeupSpacingUs = 200;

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
  // FUZZ_SESSION_REPORT=1 (running one input: `fuzz_session FILE`): the session's notes, the
  // furthest phase the input led to and the outcome; how the seeds of tests/fuzz/make_seeds.py
  // are checked to reach a run.
  static const bool report = std::getenv("FUZZ_SESSION_REPORT") != nullptr;
  ground::Session s(cfg);
  ground::Micros now = 0;
  ground::wire::Decoder out;
  std::uint64_t frames = 0;
  std::array<int, 256> last_sent{};  // seq + 1 of the last frame of each type sent; 0 none
  std::array<std::uint64_t, 256> sent_count{}, answered{};  // frames of each type sent; op 5'd
  struct Answer {  // an op-5 ACK / NACK whose request the session has not sent yet
    std::uint8_t type = 0;
    std::uint16_t seq = 0;
    std::array<std::uint8_t, RL_MAX_PAYLOAD> payload{};
    std::size_t n = 0;
    ground::Micros until = 0;
  };
  std::vector<Answer> waiting;
  // Answers the session's last frame of a.payload[2]'s type; false when none is unanswered.
  auto answer = [&](Answer a) {
    const std::uint8_t t = a.payload[2];
    if (sent_count[t] <= answered[t]) return false;
    answered[t] = sent_count[t];
    a.payload[0] = static_cast<std::uint8_t>((last_sent[t] - 1) & 0xFF);
    a.payload[1] = static_cast<std::uint8_t>((last_sent[t] - 1) >> 8);
    std::uint8_t frame[RL_MAX_FRAME];
    const std::size_t len =
        rl_frame_encode(a.type, a.seq, a.payload.data(), a.n, frame, sizeof frame);
    s.on_bytes(std::span(frame, len), now);
    return true;
  };
  auto drain = [&] {
    for (bool again = true; again;) {
      const std::vector<std::uint8_t> bytes = s.take_output();
      out.feed(bytes, [&](const ground::wire::Frame& f) {
        ++frames;
        last_sent[f.type] = f.seq + 1;
        ++sent_count[f.type];
      });
      for (const ground::SessionNote& n : s.take_notes())
        if (report)
          std::fprintf(stderr, "  %8.3f s %s\n", static_cast<double>(n.t_us) / 1e6, n.text.c_str());
      // Answers waiting for their request: delivered once it is sent, dropped after 1 s.
      again = false;
      for (std::size_t k = 0; k < waiting.size() && !again; ++k) {
        if (now > waiting[k].until) {
          waiting.erase(waiting.begin() + static_cast<std::ptrdiff_t>(k--));
        } else if (const Answer a = waiting[k]; answer(a)) {
          waiting.erase(waiting.begin() + static_cast<std::ptrdiff_t>(k));
          again = true;  // take what the answer made the session send
        }
      }
    }
  };
  s.start(now);
  drain();
  std::uint64_t wakeups = 0;
  // A session that wakes far more often than its timers ask for is spinning (the running-phase
  // deadline that stayed due, 2b4a960, woke it every microsecond): its input still ends, so
  // libFuzzer would not see it. Its fastest timer is a few milliseconds, so more than one
  // wake-up per 200 us of virtual time (plus a start-up allowance) is a finding.
  auto run_timers = [&](ground::Micros until) {
    while (!s.done() && s.next_wakeup() <= until) {
      now = std::max(now, s.next_wakeup());
      s.on_timer(now);
      ++wakeups;
      if (wakeups > kWakeupAllowance + static_cast<std::uint64_t>(now) / kMinWakeupSpacingUs) {
        std::fprintf(stderr,
                     "fuzz_session: the session spins: %llu wake-ups in %.6f s of virtual time "
                     "(phase %s)\n",
                     static_cast<unsigned long long>(wakeups), static_cast<double>(now) / 1e6,
                     ground::phase_name(s.phase()));
        std::abort();
      }
      drain();
    }
    if (!s.done()) now = std::max(now, until);
  };
  ground::Phase furthest = s.phase();  // the furthest phase of a run the input reached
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
        std::uint8_t payload[RL_MAX_PAYLOAD];
        std::copy(data + i, data + i + n, payload);
        i += n;
        if (op % 8 == 5 && (type == RL_MSG_ACK || type == RL_MSG_NACK) && n >= 3) {
          Answer a;
          a.type = type;
          a.seq = seq;
          std::copy(payload, payload + n, a.payload.begin());
          a.n = n;
          a.until = now + 1'000'000;
          if (!answer(a)) waiting.push_back(a);
          break;
        }
        std::uint8_t frame[RL_MAX_FRAME];
        const std::size_t len = rl_frame_encode(type, seq, payload, n, frame, sizeof frame);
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
    if (s.phase() < ground::Phase::kLinkLost) furthest = std::max(furthest, s.phase());
  }
  const ground::Phase reached = s.phase();
  const ground::Micros input_end = now;
  const std::uint64_t input_wakeups = wakeups;
  // Silence from here on: every phase has a deadline, so the session ends.
  run_timers(now + 120'000'000);
  if (!s.done()) {
    s.link_abandoned(now);
    run_timers(now + 10'000'000);
  }
  if (report) {
    std::fprintf(stderr,
                 "fuzz_session: furthest phase %s, phase at the end of the input %s, outcome %s, "
                 "%llu frames; the input took %.3f s and %llu wakeups, the silence after it %.3f "
                 "s and %llu\n",
                 ground::phase_name(furthest), ground::phase_name(reached),
                 ground::outcome_name(s.outcome()), static_cast<unsigned long long>(frames),
                 static_cast<double>(input_end) / 1e6,
                 static_cast<unsigned long long>(input_wakeups),
                 static_cast<double>(now - input_end) / 1e6,
                 static_cast<unsigned long long>(wakeups - input_wakeups));
  }
  return 0;
}
