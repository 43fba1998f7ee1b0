// The project's emulator scenarios end to end (config/scenarios/*.json), the session against the
// firmware on the simulated plant: outcome, integrity of every frame accepted at either end,
// credit, failsafes, and what the links cost. Also: the harness's loop is InProcessRun's.
#include <gtest/gtest.h>

#include <cstdio>

#include "ground/emu/inprocess.hpp"
#include "session_harness.hpp"

using namespace ground;
using namespace ground::test;

namespace {

struct Result {
  Outcome outcome;
  std::string text;
  LinkStats link;
  std::uint32_t robot_crc_errors;
  int wrong_at_ground, wrong_at_robot, credit_violations;
  std::size_t underruns;
  RunningStats truth;  // true error after 2 s of trajectory time, while running
};

Result run(const std::string& name, std::uint64_t seed = 0) {
  EmuCase c(name);
  if (seed != 0) c.scenario.seed = seed;
  Loop& l = c.make();
  c.watch_truth(2.0);
  l.on_truth = [&c](const emu::Truth& t) {
    if (t.has_ref && t.traj_time_s >= 2.0 && c.session->phase() == Phase::kRunning) c.truth_error.add(t.err_m);
  };
  l.run();
  Result r{c.session->outcome(),
           c.session->outcome_text(),
           c.session->link(),
           fw_link_stats(&c.robot->firmware())->crc_errors,
           l.wrong_at_ground(),
           l.wrong_at_robot(),
           l.credit_violations(),
           c.events(RL_EV_UNDERRUN_STOP),
           c.truth_error};
  std::printf("%s: %s (%s), CRC errors ground %u robot %u, resent %llu, rx gaps %llu, truth rms %.2f mm\n",
              name.c_str(), outcome_name(r.outcome), r.text.c_str(), r.link.decoder.crc_errors, r.robot_crc_errors,
              static_cast<unsigned long long>(r.link.samples_resent),
              static_cast<unsigned long long>(r.link.rx_seq_gaps), r.truth.rms() * 1e3);
  return r;
}

}  // namespace

TEST(Scenarios, NominalCompletesClean) {
  const Result r = run("nominal");
  EXPECT_EQ(r.outcome, Outcome::kCompleted) << r.text;
  // An ideal link: nothing lost, nothing resent, nothing corrupted.
  EXPECT_EQ(r.link.decoder.crc_errors, 0u);
  EXPECT_EQ(r.robot_crc_errors, 0u);
  EXPECT_EQ(r.link.rx_seq_gaps, 0u);
  EXPECT_EQ(r.link.samples_resent, 0u);
  EXPECT_EQ(r.link.retries, 0u);
  EXPECT_EQ(r.wrong_at_ground + r.wrong_at_robot + r.credit_violations, 0);
  // Plant = model, exact sensors: the H2 law tracks to well under 2 mm (test_emu: 0.4 mm).
  EXPECT_GT(r.truth.count(), 1000u);
  EXPECT_LT(r.truth.rms(), 0.002);
}

TEST(Scenarios, ReferenceCompletesWithoutResends) {
  const Result r = run("reference");
  EXPECT_EQ(r.outcome, Outcome::kCompleted) << r.text;
  // Latency and jitter (15 +- 10 ms each way at 115200 baud) but no loss: the resend timeout
  // (worst RTT + 2 telemetry periods + 20 ms) must never fire without a loss.
  EXPECT_EQ(r.link.decoder.crc_errors, 0u);
  EXPECT_EQ(r.link.rx_seq_gaps, 0u);
  EXPECT_EQ(r.link.samples_resent, 0u);
  EXPECT_EQ(r.wrong_at_ground + r.wrong_at_robot + r.credit_violations, 0);
  EXPECT_EQ(r.underruns, 0u);
  EXPECT_GT(r.truth.count(), 1000u);
  EXPECT_LT(r.truth.rms(), 0.02) << "model mismatch and friction, but centimetres at most";
}

TEST(Scenarios, OutagesRiddenOut) {
  // 300 ms outages, ~one every 10 s each way: bytes lost mid-frame (framing errors), frames
  // lost, go-backs; the 0.5 s lead rides them out. (With the scenario's seed; a few seeds in 60
  // stack an uplink outage right after a downlink one, which no lead of 0.5 s survives: while
  // the downlink is silent the session may not send beyond the last credit it saw.)
  const Result r = run("outages");
  EXPECT_EQ(r.outcome, Outcome::kCompleted) << r.text;
  EXPECT_EQ(r.underruns, 0u);
  EXPECT_GT(r.link.samples_resent, 0u) << "an uplink outage swallowed setpoints";
  EXPECT_EQ(r.link.link_losses, 0u);
  EXPECT_EQ(r.wrong_at_ground + r.wrong_at_robot + r.credit_violations, 0);
}

TEST(Scenarios, OutagesAcrossSeeds) {
  int completed = 0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const Result r = run("outages", seed);
    EXPECT_EQ(r.wrong_at_ground + r.wrong_at_robot + r.credit_violations, 0) << "seed " << seed;
    completed += r.outcome == Outcome::kCompleted ? 1 : 0;
  }
  // 56 of seeds 1..60 complete (32, 34, 43, 55 stack outages beyond the lead); 1..10 all do.
  EXPECT_EQ(completed, 10);
}

TEST(Scenarios, LossyNeverAcceptsAWrongFrame) {
  // 1 % of the bytes dropped and 0.1 % flipped, both ways, 20 +- 20 ms latency at 115200 baud.
  const Result r = run("lossy");
  EXPECT_GT(r.link.decoder.crc_errors, 0u);
  EXPECT_GT(r.robot_crc_errors, 0u);
  EXPECT_GT(r.link.rx_seq_gaps, 0u);
  // Every frame accepted at either end is, field for field, the frame sent with that seq.
  EXPECT_EQ(r.wrong_at_ground, 0);
  EXPECT_EQ(r.wrong_at_robot, 0);
  EXPECT_EQ(r.credit_violations, 0);
  // FINDING, not a goal met: the run does not complete. A frame of n bytes survives with
  // (0.99 x 0.999)^n: SETPOINTS of 5 samples (96 bytes) 35 %, telemetry (66) 48 %, SET_PARAMS
  // (64) 49 %, ACK (11) 89 %. So the handshake alone fails in about a quarter of the seeds
  // (SET_PARAMS: (1 - 0.49 x 0.89)^3 = 18 % after 3 tries), and the stream cannot keep up:
  // the robot drops every frame after a gap (go-back-N, PROTOCOL.md 8.5), and with a third of
  // the frames arriving the session delivers ~3 samples per round trip (~60-80 ms) while the
  // robot uses 3-4: an underrun within 0.5-2.2 s of trajectory time in 20 seeds of 20. What
  // does complete: the same corruption with 0.1 % drops (20/20 seeds), 0.3 % (18/20); see
  // LossyWithFewerDropsCompletes. Either the scenario (byte drops rather than frame drops) or the
  // protocol (a robot buffering beyond a gap) would have to change.
  EXPECT_TRUE(r.outcome == Outcome::kCompleted ||
              (r.outcome == Outcome::kFaulted && r.text == "robot stopped: setpoint buffer underrun") ||
              (r.outcome == Outcome::kLinkLost && r.text.rfind("no ACK for SET_", 0) == 0))
      << outcome_name(r.outcome) << ": " << r.text;
}

TEST(Scenarios, LossyWithFewerDropsCompletes) {
  // The lossy scenario with 0.1 % byte drops instead of 1 % (its 0.1 % flips and latency kept):
  // corrupted frames are refused (CRC), lost ones resent, and the run completes.
  for (std::uint64_t seed : {3u, 4u, 5u}) {
    EmuCase c("lossy");
    c.scenario.seed = seed;
    c.scenario.uplink.drop_rate = c.scenario.downlink.drop_rate = 0.001;
    Loop& l = c.make();
    l.run();
    EXPECT_EQ(c.session->outcome(), Outcome::kCompleted) << "seed " << seed << ": " << c.session->outcome_text();
    EXPECT_GT(c.session->link().decoder.crc_errors, 0u);
    EXPECT_GT(c.session->link().samples_resent, 0u);
    EXPECT_EQ(c.events(RL_EV_UNDERRUN_STOP), 0u);
    EXPECT_EQ(l.wrong_at_ground(), 0);
    EXPECT_EQ(l.wrong_at_robot(), 0);
    EXPECT_EQ(l.credit_violations(), 0);
  }
}

TEST(Scenarios, HarnessLoopIsInProcessRun) {
  // The Loop steps as emu::InProcessRun does: without filters, the same scenario gives the same
  // run, byte for byte (the same virtual end and the same counts).
  for (const char* name : {"nominal", "reference", "outages"}) {
    EmuCase a(name);
    Loop& l = a.make();
    const Micros end = l.run();
    EmuCase b(name);
    Session s(b.cfg);
    emu::EmuRobot robot(b.scenario);
    emu::InProcessRun ip(s, robot, b.scenario);
    std::uint64_t tx = 0, rx = 0;
    ip.on_bytes = [&](runlog::RecordKind k, Micros, std::span<const std::uint8_t> bytes) {
      (k == runlog::RecordKind::kTx ? tx : rx) += bytes.size();
    };
    const emu::InProcessResult res = ip.run();
    EXPECT_EQ(static_cast<Micros>(res.virtual_s * 1e6 + 0.5), end) << name;
    EXPECT_EQ(s.outcome(), a.session->outcome()) << name;
    EXPECT_EQ(s.link().tx_bytes, a.session->link().tx_bytes) << name;
    EXPECT_EQ(s.link().rx_bytes, a.session->link().rx_bytes) << name;
    EXPECT_EQ(tx, s.link().tx_bytes) << name;
    EXPECT_EQ(rx, s.link().rx_bytes) << name;
    EXPECT_EQ(s.link().samples_resent, a.session->link().samples_resent) << name;
  }
}
