// `ground tx --emulate` (the in-process emulator in virtual time) as the real binary, and
// the same runs rebuilt in the test with the emulator API to see what the robot really sent.
//
// Reference runs (config/robot.json, config/gains.json, scenario nominal unless said):
//   circle (default): radius 0.5 m at 0.2 m/s, ramps T_r = 1.5 V / a = 1.5 * 0.2 / 0.25 = 1.2 s;
//     duration 2 pi 0.5 / 0.2 + 1.2 = 16.908 s: samples every 20 ms up to index
//     ceil(16.908 / 0.02) = 846, so 847 samples and a reference of 846 * 0.02 = 16.92 s.
//   square (default): side 1 m, sharp corners, 4 / 0.2 + 1.2 = 21.2 s: 1061 samples, 21.2 s.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <map>
#include <thread>

#include "ground/config.hpp"
#include "ground/emu/channel.hpp"
#include "ground/emu/robot.hpp"
#include "ground/emu/scenario.hpp"
#include "ground/session.hpp"
#include "ground/trajectory_spec.hpp"
#include "ground/version.hpp"
#include "itest.hpp"
#include "log_util.hpp"

namespace ground::itest {
namespace {

using ::testing::HasSubstr;

struct TxRun {
  RunOutput out;
  nlohmann::json summary;  // stdout (--json)
};

// `ground tx --emulate --json <args>`.
TxRun tx_emulate(const std::string& dir, const std::vector<std::string>& args,
                 const std::string& name = "tx") {
  std::vector<std::string> argv{kGround, "tx", "--emulate", "--json"};
  argv.insert(argv.end(), args.begin(), args.end());
  TxRun r;
  r.out = run(argv, dir + "/" + name + ".out", dir + "/" + name + ".err", 60s);
  EXPECT_FALSE(r.out.timed_out);
  try {
    r.summary = nlohmann::json::parse(r.out.out);
  } catch (const std::exception& e) {
    ADD_FAILURE() << "stdout is not JSON: " << e.what() << "\n" << r.out.out << "\n" << r.out.err;
  }
  return r;
}

struct Expect {
  double traj_duration_s;
  std::uint64_t samples;  // setpoint samples
  double rms_m, max_m;    // bounds after settling, recomputed from the pose estimate
  double true_rms_m, true_max_m;
};

// What every completed nominal run must show, and the tracking bounds of `e`.
void check_completed(const TxRun& r, const Expect& e) {
  const nlohmann::json& j = r.summary;
  ASSERT_TRUE(r.out.status.exited);
  EXPECT_EQ(r.out.status.code, 0) << r.out.err;
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j.at("outcome"), "completed");
  EXPECT_EQ(j.at("exit_code"), 0);
  EXPECT_EQ(j.at("segments"), 1);
  EXPECT_NEAR(j.at("traj_duration_s").get<double>(), e.traj_duration_s, 1e-9);
  EXPECT_EQ(j.at("setpoint_samples"), e.samples);
  // One telemetry frame every 20 ms of the run, none lost on the ideal link.
  const double dur = j.at("duration_s").get<double>();
  EXPECT_NEAR(j.at("telemetry_frames").get<double>(), dur / 0.02, 2.0);
  // Error samples: the telemetry from trajectory time 2 s (--settle) to the end.
  EXPECT_NEAR(j.at("tracking").at("samples").get<double>(), (e.traj_duration_s - 2.0) / 0.02, 3.0);
  const nlohmann::json& link = j.at("link");
  for (const char* k : {"crc_errors", "cobs_errors", "short_frames", "unpack_errors", "rx_seq_gaps",
                        "retransmitted_samples", "bytes_dropped"}) {
    EXPECT_EQ(link.at(k), 0) << k;
  }
  // A PING a second: 17 s or more of run.
  EXPECT_GE(link.at("rtt_samples").get<int>(), static_cast<int>(dur) - 1);
  const nlohmann::json& robot = j.at("robot");
  EXPECT_EQ(robot.at("traj_done"), true);
  EXPECT_EQ(robot.at("stopped"), true);
  EXPECT_EQ(robot.at("watchdog_stops"), 0);
  EXPECT_EQ(robot.at("underruns"), 0);
  EXPECT_EQ(robot.at("estops"), 0);
  const nlohmann::json& t = j.at("tracking");
  EXPECT_LE(t.at("rms_err_m").get<double>(), e.rms_m);
  EXPECT_LE(t.at("max_err_m").get<double>(), e.max_m);
  EXPECT_LE(t.at("true_rms_err_m").get<double>(), e.true_rms_m);
  EXPECT_LE(t.at("true_max_err_m").get<double>(), e.true_max_m);
  // The robot's own report and the recomputation from its pose agree to a fraction of a mm.
  EXPECT_NEAR(t.at("rms_err_robot_m").get<double>(), t.at("rms_err_m").get<double>(), 0.1e-3);
  std::printf(
      "[ figures  ] rms %.3f mm, max %.3f mm, true rms %.3f mm, max %.3f mm, peak %.2f V, "
      "saturated %.2f %%\n",
      t.at("rms_err_m").get<double>() * 1e3, t.at("max_err_m").get<double>() * 1e3,
      t.at("true_rms_err_m").get<double>() * 1e3, t.at("true_max_err_m").get<double>() * 1e3,
      robot.at("peak_volts").get<double>(), robot.at("saturated_pct").get<double>());
}

// ---- 2. nominal runs --------------------------------------------------------------------------
//
// Bounds. The nominal scenario is the exact model (plant = the firmware's model, ideal INS,
// the robot's encoder resolution, ideal link), where the law converges to numerical zero up to
// the encoder quantisation and the 20 ms sampling of the reference: sub-millimetre on a circle.
// The bounds are a few times the errors seen (circle: rms 0.09 mm, max 0.31 mm) so that retuned
// gains pass, while a broken stream, wrong units or a frame mismatch give centimetres.

TEST(TxEmulate, CircleH2) {
  const std::string dir = test_dir();
  const TxRun r = tx_emulate(dir, {"--traj", "circle", "--no-log"});
  check_completed(r, {16.92, 847, 0.5e-3, 1.5e-3, 1.0e-3, 2.0e-3});
  EXPECT_EQ(r.summary.at("controller"), "h2");
  EXPECT_EQ(r.summary.at("robot").at("saturated_pct"), 0.0);
}

// The sharp square: at each corner the reference velocity turns through 90 degrees at once
// (a step of 0.2 sqrt 2 = 0.28 m/s) with pddot_r = 0, which no robot can follow; the error
// grows at about that rate until the loop catches it, over its error time constant
// (eta / eig(Phi), 42 ms with the default gains): 0.28 * 0.042 = 12 mm at most. Between the
// corners the error returns to the circle's level, hence rms <= 2 mm.
TEST(TxEmulate, SquareH2) {
  const std::string dir = test_dir();
  const TxRun r = tx_emulate(dir, {"--traj", "square", "--no-log"});
  check_completed(r, {21.2, 1061, 2.0e-3, 12.0e-3, 3.0e-3, 14.0e-3});
}

// The baseline controller, selected by the command line: SET_GAINS carries controller 2 and
// the robot's telemetry says Kanayama+PI is running. Kinematic law + wheel PI, no model: a
// little looser than H2 on the circle (seen: rms 0.19 mm, max 1.0 mm; square rms 1.0, max 4.8).
TEST(TxEmulate, KanayamaPiCircleAndSquare) {
  const std::string dir = test_dir();
  const TxRun c = tx_emulate(
      dir, {"--traj", "circle", "--controller", "kanayama_pi", "--log", dir + "/circle.glog"});
  check_completed(c, {16.92, 847, 1.0e-3, 3.0e-3, 1.5e-3, 3.0e-3});
  EXPECT_EQ(c.summary.at("controller"), "kanayama_pi");
  // The paper's cost J for the baseline too (the H2 weights SET_GAINS carries): a number, and
  // small on a circle tracked to a millimetre.
  ASSERT_TRUE(c.summary.at("tracking").contains("h2_cost"));
  ASSERT_TRUE(c.summary.at("tracking").at("h2_cost").is_number());
  EXPECT_GT(c.summary.at("tracking").at("h2_cost").get<double>(), 0.0);
  EXPECT_LT(c.summary.at("tracking").at("h2_cost").get<double>(), 1.0);
  const LogContents log = read_log(dir + "/circle.glog");
  ASSERT_EQ(log.tx_count(RL_MSG_SET_GAINS), 1u);
  for (const auto& f : log.tx) {
    if (const auto* g = std::get_if<wire::SetGains>(&f.frame.msg)) {
      EXPECT_EQ(g->raw.controller, RL_CTRL_KANAYAMA_PI);
    }
  }
  std::size_t running = 0, kanayama = 0;
  for (const auto& p : log.points) {
    if (p.tm.state != RL_ST_RUNNING) continue;
    ++running;
    kanayama += (p.tm.flags & RL_TF_CTRL_KANAYAMA) ? 1u : 0u;
  }
  EXPECT_GT(running, 800u);
  EXPECT_EQ(kanayama, running);
  EXPECT_EQ(log.final_summary() ? *log.final_summary() : nlohmann::json(), c.summary);

  const TxRun s =
      tx_emulate(dir, {"--traj", "square", "--controller", "kanayama_pi", "--no-log"}, "square");
  check_completed(s, {21.2, 1061, 3.0e-3, 12.0e-3, 3.5e-3, 14.0e-3});
}

// h2i end to end: `--controller h2i` sends the 49-byte SET_GAINS with the gains file's integral
// block, the robot runs it (not Kanayama: the flag stays clear), the summary names it, and it
// tracks the nominal circle at least as tightly as the H2 bounds of CircleAndSquare.
TEST(TxEmulate, H2iCircle) {
  const std::string dir = test_dir();
  const TxRun c =
      tx_emulate(dir, {"--traj", "circle", "--controller", "h2i", "--log", dir + "/h2i.glog"});
  check_completed(c, {16.92, 847, 1.0e-3, 3.0e-3, 1.5e-3, 3.0e-3});
  EXPECT_EQ(c.summary.at("controller"), "h2i");
  const GainsConfig file = GainsConfig::load(kConfig + "gains.json");
  ASSERT_TRUE(file.h2i);
  const LogContents log = read_log(dir + "/h2i.glog");
  ASSERT_EQ(log.tx_count(RL_MSG_SET_GAINS), 1u);
  for (const auto& f : log.tx) {
    if (const auto* g = std::get_if<wire::SetGains>(&f.frame.msg)) {
      EXPECT_EQ(g->raw.controller, RL_CTRL_H2I);
      EXPECT_EQ(g->raw.h2i_ki, static_cast<float>(file.h2i->ki));
      EXPECT_EQ(g->raw.h2i_fmax, static_cast<float>(file.h2i->fmax));
    }
  }
  std::size_t running = 0, kanayama = 0;
  for (const auto& p : log.points) {
    if (p.tm.state != RL_ST_RUNNING) continue;
    ++running;
    kanayama += (p.tm.flags & RL_TF_CTRL_KANAYAMA) ? 1u : 0u;
  }
  EXPECT_GT(running, 800u);
  EXPECT_EQ(kanayama, 0u);
  // The run's title names it.
  EXPECT_THAT(c.out.err + c.out.out, testing::HasSubstr("H2i"));
}

// ---- the truth-fed diagnostic (scenario controller_state) ------------------------------------

TEST(TxEmulate, TruthFedControlReportsTheTruthAsItsEstimateAndAMisspeltValueIsRefused) {
  const std::string dir = test_dir();
  nlohmann::json j = jsonconf::load_file(kConfig + "scenarios/reference.json");
  j["controller_state"] = "truth";
  write_file(dir + "/truth.json", j.dump());
  j["controller_state"] = "truht";
  write_file(dir + "/truht.json", j.dump());
  // A misspelt value: a configuration error naming the field, the value and the choices, exit 2,
  // before any run.
  const RunOutput bad = run({kGround, "tx", "--emulate", "--traj", "circle", "--scenario",
                             dir + "/truht.json", "--no-log"},
                            dir + "/bad.out", dir + "/bad.err", 60s);
  EXPECT_EQ(bad.status.code, 2) << bad.err;
  EXPECT_THAT(bad.err,
              HasSubstr("truht.json: controller_state = \"truht\" is not one of: estimate, truth"));
  EXPECT_EQ(bad.out, "");
  // Truth-fed: the robot's estimate is the truth at every control tick, so the tracking error
  // recomputed from its telemetry (the estimate) is the true error (both after --settle, the
  // telemetry at 50 Hz, the truth at the ticks: the same to sampling, measured 0.004 mm apart);
  // estimate-fed, the reference circle's differ by the estimate's error (0.257 against 0.694 mm).
  const TxRun truth =
      tx_emulate(dir, {"--traj", "circle", "--scenario", dir + "/truth.json", "--no-log"}, "truth");
  ASSERT_EQ(truth.out.status.code, 0) << truth.out.err;
  const nlohmann::json& t = truth.summary.at("tracking");
  EXPECT_NEAR(t.at("rms_err_m").get<double>(), t.at("true_rms_err_m").get<double>(), 0.02e-3);
  const TxRun est =
      tx_emulate(dir, {"--traj", "circle", "--scenario", "reference", "--no-log"}, "estimate");
  ASSERT_EQ(est.out.status.code, 0) << est.out.err;
  const nlohmann::json& e = est.summary.at("tracking");
  EXPECT_GT(std::abs(e.at("rms_err_m").get<double>() - e.at("true_rms_err_m").get<double>()),
            0.1e-3);
  std::printf(
      "[ figures  ] reference circle rms from the estimate / true: truth-fed %.4f / %.4f "
      "mm, estimate-fed %.4f / %.4f mm\n",
      t.at("rms_err_m").get<double>() * 1e3, t.at("true_rms_err_m").get<double>() * 1e3,
      e.at("rms_err_m").get<double>() * 1e3, e.at("true_rms_err_m").get<double>() * 1e3);
}

// ---- 3a. the lossy link -----------------------------------------------------------------------

// The binary: the run completes in spite of the losses, and they were seen (counted).
TEST(TxEmulateFaults, LossyLinkRunCompletes) {
  const std::string dir = test_dir();
  const TxRun r = tx_emulate(dir, {"--traj", "circle", "--scenario", "lossy", "--no-log"});
  EXPECT_EQ(r.out.status.code, 0) << r.out.err;
  ASSERT_TRUE(r.summary.is_object());
  EXPECT_EQ(r.summary.at("outcome"), "completed") << r.summary.at("outcome_text");
  EXPECT_GT(r.summary.at("link").at("crc_errors").get<int>(), 0);
  EXPECT_GT(r.summary.at("link").at("rx_seq_gaps").get<int>(), 0);
  EXPECT_EQ(r.summary.at("robot").at("traj_done"), true);
}

// The in-process run of `ground tx --emulate`, rebuilt here step for step (the order of
// InProcessRun::run) with a tap on the robot's UART output before the downlink channel.
struct TapRun {
  RobotConfig robot = RobotConfig::load(kConfig + "robot.json");
  GainsConfig gains = GainsConfig::load(kConfig + "gains.json");
  emu::Scenario scenario;
  std::unique_ptr<Session> session;
  std::unique_ptr<emu::EmuRobot> emu;
  std::vector<std::uint8_t> robot_raw;  // every byte the firmware wrote
  std::vector<std::uint8_t> ground_rx;  // every byte delivered to the session
  std::vector<std::uint8_t> ground_tx;  // every byte the session sent
  std::vector<wire::Frame> accepted;    // frames the session accepted
  std::vector<PlantState> world;        // the true world pose every 10 ms
  Micros end_us = 0;

  // As cmd_tx.cpp builds it for `--traj <spec> --emulate --scenario <scenario>`.
  TapRun(const std::string& scenario_path, const std::string& name, const TrajectorySpec& spec,
         bool resume = false, double align_s = SessionConfig{}.align_s) {
    scenario = emu::load_scenario(scenario_path, name, robot);
    SessionConfig cfg;
    cfg.align_s = align_s;
    cfg.params = to_wire(robot);
    cfg.gains = to_wire(gains);
    const Pose2 origin{};
    cfg.trajectory = make_trajectory(spec, &origin);
    cfg.anchor_reference = [spec](const Pose2& c) -> std::shared_ptr<const Trajectory> {
      return make_trajectory(spec, &c);
    };
    cfg.resume = resume;
    // tx's link plan: the scenario's slower link direction (baud / 10 bytes/s, 115200 when
    // unlimited); at 57600 baud and up the plan keeps the defaults and only paces setpoints.
    unsigned baud = 0;
    for (unsigned bd : {scenario.uplink.baud, scenario.downlink.baud})
      if (bd > 0 && (baud == 0 || bd < baud)) baud = bd;
    cfg.link_byte_rate = (baud > 0 ? baud : 115200u) / 10.0;
    cfg.tool_major = static_cast<std::uint8_t>(kVersionMajor);
    cfg.tool_minor = static_cast<std::uint8_t>(kVersionMinor);
    cfg.session_id = 1;
    session = std::make_unique<Session>(cfg);
    session->on_frame_rx = [this](const wire::Frame& f, Micros) { accepted.push_back(f); };
    emu = std::make_unique<emu::EmuRobot>(scenario);
  }

  void run() {
    emu::ByteChannel up(scenario.uplink, scenario.seed * 2654435761u + 1);
    emu::ByteChannel down(scenario.downlink, scenario.seed * 2654435761u + 2);
    std::vector<std::uint8_t> buf;
    Micros lost_at = -1;
    Micros t = 0;
    session->start(t);
    for (; t <= 600'000'000; t += emu::EmuRobot::kPlantPeriodUs) {
      buf.clear();
      if (up.receive(t, buf) > 0) emu->deliver(buf);
      emu->step(t);
      if (emu->has_tx()) {
        const std::vector<std::uint8_t> out = emu->take_tx();
        robot_raw.insert(robot_raw.end(), out.begin(), out.end());
        down.send(out, t);
      }
      buf.clear();
      if (down.receive(t, buf) > 0) {
        ground_rx.insert(ground_rx.end(), buf.begin(), buf.end());
        session->on_bytes(buf, t);
      }
      if (t >= session->next_wakeup()) session->on_timer(t);
      if (session->phase() == Phase::kLinkLost) {
        if (lost_at < 0) lost_at = t;
        if (t - lost_at >= 200'000) {  // InProcessOptions::reopen_after_s
          lost_at = -1;
          session->link_reopened(t);
        }
      }
      if (session->has_output()) {
        const std::vector<std::uint8_t> out = session->take_output();
        ground_tx.insert(ground_tx.end(), out.begin(), out.end());
        up.send(out, t);
      }
      (void)session->take_notes();
      if (t % 10'000 == 0) world.push_back(emu->plant().state());
      if (session->done()) break;
    }
    end_us = t;
  }
};

std::vector<std::uint8_t> concat(const LogContents&, const std::string& path,
                                 runlog::RecordKind kind) {
  std::vector<std::uint8_t> out;
  const std::vector<std::uint8_t> bytes = runlog::read_file(path);
  runlog::Parser p(bytes, path);
  while (const auto r = p.next()) {
    if (r->kind == kind) out.insert(out.end(), r->payload.begin(), r->payload.end());
  }
  return out;
}

// Zero wrong frames accepted: every frame the ground accepted through 1e-3 bit flips and 1 %
// byte drops is, field for field, the frame the robot sent with that sequence number. Checked
// on the session's own deliveries and on the binary's log (the same run: identical bytes).
TEST(TxEmulateFaults, LossyLinkAcceptsNoWrongFrame) {
  const std::string dir = test_dir();
  TrajectorySpec spec;  // circle, defaults
  TapRun tap(kConfig + "scenarios/lossy.json", "lossy", spec);
  tap.run();

  // The robot's output, before the channel: a clean stream of consecutive sequence numbers.
  wire::Decoder robot_dec;
  std::map<std::uint16_t, wire::Frame> sent;
  std::optional<std::uint16_t> prev;
  robot_dec.feed(tap.robot_raw, [&](const wire::Frame& f) {
    if (prev) {
      EXPECT_EQ(f.seq, static_cast<std::uint16_t>(*prev + 1));
    }
    prev = f.seq;
    sent.emplace(f.seq, f);
  });
  EXPECT_EQ(
      robot_dec.stats().crc_errors + robot_dec.stats().cobs_errors + robot_dec.unpack_errors(), 0u);
  ASSERT_GT(sent.size(), 50u);
  ASSERT_LT(sent.size(), 65536u);  // no sequence wrap: the seq identifies the frame

  auto check_frames = [&](const std::vector<wire::Frame>& got, const char* who) {
    std::size_t wrong = 0;
    for (const wire::Frame& f : got) {
      const auto it = sent.find(f.seq);
      const bool ok = it != sent.end() && it->second.type == f.type && it->second.msg == f.msg;
      if (!ok) {
        ++wrong;
        ADD_FAILURE() << who << " accepted a frame the robot did not send: seq " << f.seq << " "
                      << wire::describe(f.msg);
      }
    }
    EXPECT_EQ(wrong, 0u) << who;
    // The losses were real: some frames never arrived, some arrived corrupted and were refused.
    EXPECT_LT(got.size(), sent.size()) << who;
    EXPECT_GT(got.size(), sent.size() / 4) << who;
  };
  check_frames(tap.accepted, "the session");
  EXPECT_GT(tap.session->link().decoder.crc_errors, 0u);

  // The binary's run of the same scenario is the same run: identical bytes both ways; its log's
  // RX records, decoded as replay and the analyzer do, give only frames the robot sent.
  const std::string log_path = dir + "/lossy.glog";
  const TxRun r = tx_emulate(dir, {"--traj", "circle", "--scenario", "lossy", "--log", log_path});
  const LogContents log = read_log(log_path);
  const std::vector<std::uint8_t> rx = concat(log, log_path, runlog::RecordKind::kRx);
  const std::vector<std::uint8_t> tx = concat(log, log_path, runlog::RecordKind::kTx);
  ASSERT_EQ(tx.size(), tap.ground_tx.size()) << "the rebuilt run differs from the binary's";
  ASSERT_TRUE(tx == tap.ground_tx) << "the rebuilt run differs from the binary's";
  ASSERT_TRUE(rx == tap.ground_rx);
  std::vector<wire::Frame> from_log;
  for (const auto& f : log.rx) from_log.push_back(f.frame);
  check_frames(from_log, "the log");
  EXPECT_EQ(from_log.size(), tap.accepted.size());
  EXPECT_GT(log.rx_decoder.crc_errors, 0u);
  EXPECT_EQ(r.summary.at("link").at("crc_errors"), log.rx_decoder.crc_errors);
  std::printf(
      "[ figures  ] robot sent %zu frames, ground accepted %zu, CRC errors %u, COBS errors %u, 0 "
      "wrong\n",
      sent.size(), from_log.size(), log.rx_decoder.crc_errors, log.rx_decoder.cobs_errors);
}

// ---- 7. --resume after the link dropped and came back -------------------------------------------

// Rare long downlink outages (1.5 s, longer than the 1 s link timeout): the ground declares the
// link lost, the in-process link "reopens" 0.2 s later, and the handshake runs again. With this
// seed the outage comes once, about 12 s into the run (checked below, so a change of the
// outage draw cannot make the test pass vacuously).
const char* kOutageScenario = R"({
  "description": "one long downlink outage",
  "seed": 4,
  "downlink": { "latency_ms": 5, "outage_rate_hz": 0.08, "outage_ms": 1500 }
})";

TEST(TxEmulateResume, WithoutResumeTheRunStopsWithExit3) {
  const std::string dir = test_dir();
  write_file(dir + "/outage.json", kOutageScenario);
  const TxRun r =
      tx_emulate(dir, {"--traj", "circle", "--scenario", dir + "/outage.json", "--no-log"});
  EXPECT_EQ(r.out.status.code, 3) << r.out.err;
  EXPECT_THAT(r.out.err, HasSubstr("link lost: no frames from the robot for 1.0 s"));
  ASSERT_TRUE(r.summary.is_object());
  EXPECT_EQ(r.summary.at("outcome"), "link lost");
  EXPECT_EQ(r.summary.at("outcome_text"),
            "link was lost; the robot is stopped (use --resume to continue)");
  // The robot was stopped (by the HELLO that found it running) short of the end.
  EXPECT_EQ(r.summary.at("robot").at("traj_done"), false);
}

TEST(TxEmulateResume, ResumeContinuesTheReference) {
  const std::string dir = test_dir();
  write_file(dir + "/outage.json", kOutageScenario);
  // --align 0: the seed's outage falls where this test wants it in a run started at once.
  const TxRun r = tx_emulate(dir, {"--traj", "circle", "--scenario", dir + "/outage.json",
                                   "--resume", "--no-log", "--align", "0"});
  EXPECT_EQ(r.out.status.code, 0) << r.out.err;
  EXPECT_THAT(r.out.err, HasSubstr("link lost: no frames from the robot for 1.0 s"));
  EXPECT_THAT(r.out.err, HasSubstr("link reopened: handshake again"));
  EXPECT_THAT(r.out.err, HasSubstr("resuming at t="));
  ASSERT_TRUE(r.summary.is_object());
  EXPECT_EQ(r.summary.at("outcome"), "completed");
  EXPECT_EQ(r.summary.at("segments"), 2);
  EXPECT_EQ(r.summary.at("robot").at("traj_done"), true);
  EXPECT_LE(r.summary.at("tracking").at("rms_err_m").get<double>(), 0.5e-3);

  // In the world, the resumed reference continues the same circle. It was anchored at the
  // robot's controlled point C = A + L (cos, sin) = (L, 0) heading +x (start pose 0, 0, 0), so
  // counter-clockwise its centre is (L, 0.5) and C stays 0.5 m from it, before the outage,
  // through the watchdog stop (along the path), and after the re-anchored restart. 10 mm
  // covers the tracking error; a resumed reference placed or turned wrongly leaves the circle
  // by decimetres.
  TrajectorySpec spec;
  TapRun tap(dir + "/outage.json", "outage", spec, /*resume=*/true, /*align_s=*/0);  // as above
  tap.run();
  ASSERT_TRUE(tap.session->done());
  EXPECT_EQ(tap.session->outcome(), Outcome::kCompleted) << tap.session->outcome_text();
  EXPECT_EQ(tap.session->link().link_losses, 1u);
  const double L = tap.robot.lookahead_m;
  double worst = 0, worst_t = 0, arc = 0;
  std::optional<Eigen::Vector2d> prev;
  for (std::size_t i = 0; i < tap.world.size(); ++i) {
    const PlantState& s = tap.world[i];
    const Eigen::Vector2d c(s.x_m + L * std::cos(s.theta_rad), s.y_m + L * std::sin(s.theta_rad));
    const double off = std::abs((c - Eigen::Vector2d(L, 0.5)).norm() - 0.5);
    if (off > worst) {
      worst = off;
      worst_t = static_cast<double>(i) * 0.01;
    }
    if (prev) arc += (c - *prev).norm();
    prev = c;
  }
  EXPECT_LT(worst, 0.010) << "C left the circle by " << worst * 1e3 << " mm at t = " << worst_t
                          << " s";
  // It went round once and ended where the reference ends, at rest at its start (L, 0): the
  // stop and the restart happen along the path, so nothing is driven twice or skipped. The
  // uninterrupted run travels 2 pi 0.5 = 3.142 m; 3 cm allows for the stop and the re-ramp.
  ASSERT_FALSE(tap.world.empty());
  const PlantState& end = tap.world.back();
  const Eigen::Vector2d c_end(end.x_m + L * std::cos(end.theta_rad),
                              end.y_m + L * std::sin(end.theta_rad));
  EXPECT_LT((c_end - Eigen::Vector2d(L, 0.0)).norm(), 0.01)
      << "the run ended at (" << c_end.x() << ", " << c_end.y()
      << "), not at the end of the circle (" << L << ", 0)";
  EXPECT_NEAR(arc, 2 * M_PI * 0.5, 0.03);
  std::printf(
      "[ figures  ] resumed run: C within %.2f mm of the circle, arc %.3f m, ends %.1f mm from the "
      "end\n",
      worst * 1e3, arc, (c_end - Eigen::Vector2d(L, 0.0)).norm() * 1e3);
}

// ---- Ctrl-C in virtual time: the signal reaches the run on the io_context ----------------------

// `ground tx --emulate` runs the session in virtual time on the io_context that also waits for
// SIGINT: the handler asks the run for a STOP at its next step, a second signal for an ESTOP.
// At --realtime the run lasts the 16.9 s of the circle, so the signal comes while it moves; a
// slow STOP (0.1 m/s^2: 2 s to rest from 0.2 m/s) leaves time for the second signal.
bool wait_err(Process& p, const std::string& what, std::chrono::milliseconds timeout) {
  return p.wait_for_err([&](const std::string& e) { return e.find(what) != std::string::npos; },
                        timeout);
}

// Runs `ground tx --traj circle --emulate <args>`, interrupts it once the robot has started
// (`twice`: again once the STOP is acknowledged) and checks it exits 130 with the STOP note.
void interrupt_tx(const std::string& dir, const std::vector<std::string>& args, bool twice) {
  std::vector<std::string> argv{kGround, "tx", "--traj", "circle", "--emulate"};
  argv.insert(argv.end(), args.begin(), args.end());
  Process tx = Process::spawn(argv, dir + "/tx.out", dir + "/tx.err");
  ASSERT_TRUE(wait_err(tx, "robot event: started", 20s)) << tx.err();
  // Let the robot get up to speed first (with --realtime: 1 s of the 1.2 s ramp, 0.18 m/s),
  // so that a STOP at 0.1 m/s^2 takes ~2 s and the second signal finds it still stopping. Sent
  // just after "started", on a loaded host the STOP found the robot at rest at once, the run
  // ended, and the second signal reached a process already past its handler.
  std::this_thread::sleep_for(1s);
  tx.signal(SIGINT);
  if (twice) {
    ASSERT_TRUE(wait_err(tx, "STOP acknowledged", 5s)) << tx.err();
    tx.signal(SIGINT);
  }
  const auto st = tx.wait_for(10s);
  ASSERT_TRUE(st.has_value()) << "tx ignored SIGINT:\n" << tx.err();
  EXPECT_TRUE(st->exited && st->code == 130) << st->str() << "\n" << tx.err();
  EXPECT_THAT(tx.err(), HasSubstr("interrupted: sending STOP (interrupt again for ESTOP)"));
}

TEST(TxEmulateInterrupt, SigintStopsThenEstopsAndExits130) {
  const std::string dir = test_dir();
  for (const bool twice : {false, true}) {
    SCOPED_TRACE(twice ? "two signals" : "one signal");
    const std::string log_path = dir + (twice ? "/twice.glog" : "/once.glog");
    interrupt_tx(dir, {"--realtime", "--stop-decel", "0.1", "--log", log_path}, twice);
    const LogContents log = read_log(log_path);
    EXPECT_FALSE(log.stats.torn_tail);
    EXPECT_EQ(log.tx_count(RL_MSG_STOP), 1u);
    if (twice) {
      EXPECT_GE(log.tx_count(RL_MSG_ESTOP), 1u);
    } else {
      EXPECT_EQ(log.tx_count(RL_MSG_ESTOP), 0u);
    }
    EXPECT_FALSE(log.summary.traj_done);
  }
  // As fast as it computes (no --realtime): 200 laps are 3 143 s of virtual time, seconds of
  // wall time after the start; the signal is seen between two batches of steps.
  interrupt_tx(dir, {"--laps", "200", "--no-log"}, false);
  EXPECT_THAT(slurp(dir + "/tx.out"), HasSubstr("outcome                    interrupted"));
}

}  // namespace
}  // namespace ground::itest

namespace ground::itest {
namespace {

// ---- the line's speed and the estimator (issue 11) ------------------------------------------

// The reference scenario with every random source off (INS noise, link jitter) but its gyro bias
// (0.01 rad/s), its link at `baud`: the run is deterministic, and only its timing depends on the
// line (a slower line takes longer to reach START).
std::string quiet_reference(unsigned baud) {
  nlohmann::json j = jsonconf::load_file(kConfig + "scenarios/reference.json");
  j["ins"]["yaw_noise_std_rad"] = 0.0;
  j["ins"]["yaw_rate_noise_std_radps"] = 0.0;
  j["ins"]["accel_noise_std_mps2"] = 0.0;
  for (const char* dir : {"uplink", "downlink"}) {
    j[dir]["jitter_ms"] = 0.0;
    j[dir]["baud"] = baud;
  }
  return j.dump(2);
}

TEST(TxEmulateLink, TrueErrorDoesNotDependOnTheLinesSpeed) {
  // The robot's own error (estimate against reference) was the same at every baud, its true
  // error was not: 9600 baud 0.607 mm, 38400 0.440, 115200 0.735 on this scenario, and the same
  // 0.467-0.473 mm at every baud without the gyro bias. The firmware learned the bias at rest
  // only after 100 ms without counts, with a 0.1 s low-pass, and took ARMED (motors on, the
  // robot creeping below one count while holding its start point) for rest: the bias estimate
  // at the start of the run depended on how long the handshake and the prefill took, i.e. on the
  // line. Now the bias is known after a few ticks at rest and only learned with the motors off.
  const std::string dir = test_dir();
  double rms[2] = {0, 0};
  const unsigned bauds[2] = {9600, 115200};
  for (int i = 0; i < 2; ++i) {
    const std::string scen = dir + "/quiet_" + std::to_string(bauds[i]) + ".json";
    write_file(scen, quiet_reference(bauds[i]));
    const TxRun r = tx_emulate(dir, {"--traj", "circle", "--scenario", scen, "--no-log"},
                               "quiet_" + std::to_string(bauds[i]));
    ASSERT_EQ(r.out.status.code, 0) << r.out.err;
    rms[i] = r.summary.at("tracking").at("true_rms_err_m").get<double>();
  }
  std::printf("[ figures  ] true rms, quiet reference circle: 9600 baud %.3f mm, 115200 %.3f mm\n",
              rms[0] * 1e3, rms[1] * 1e3);
  EXPECT_NEAR(rms[0] / rms[1], 1.0, 0.05);
  EXPECT_LT(rms[1], 0.55e-3);  // the bias no longer adds to it (0.47 mm without any bias)
}

// The most wire bytes in any 1 s window (t - 1 s, t] of the frames' times: each frame
// re-encoded (its bytes on the wire, delimiter included), counted when it completed.
std::uint64_t peak_1s_of_frames(const std::vector<TimedFrame>& frames) {
  std::uint64_t peak = 0, sum = 0;
  std::size_t first = 0;
  std::vector<std::size_t> bytes;
  for (const TimedFrame& f : frames) {
    std::vector<std::uint8_t> out;
    bytes.push_back(wire::encode(f.frame.msg, f.frame.seq, out));
  }
  for (std::size_t i = 0; i < frames.size(); ++i) {
    sum += bytes[i];
    while (frames[first].t_us + 1'000'000 <= frames[i].t_us) {
      sum -= bytes[first];
      ++first;
    }
    peak = std::max(peak, sum);
  }
  return peak;
}

TEST(TxEmulateLink, NoOneSecondWindowUsesMoreThanHalfTheLineAt9600And19200) {
  // Issue 11: each direction's use of the line <= 50 %, in every 1 s window, not only on
  // average. The reference scenario (with its noise) on a 9600 and a 19200 baud line, circle and
  // square: 960 and 1920 bytes/s each way, so at most 480 and 960 bytes in any second. Measured
  // by the summary (RunAnalyzer: every byte at the time its record was written or read) and
  // checked against the frames of the log. Before: robot -> ground 84 % at 9600 and 53.5 % at 19200
  // (the robot's 50 Hz default telemetry until SET_PARAMS), ground -> robot 51 % at 9600 (the
  // prefill).
  const std::string dir = test_dir();
  for (const unsigned baud : {9600u, 19200u}) {
    nlohmann::json j = jsonconf::load_file(kConfig + "scenarios/reference.json");
    for (const char* d : {"uplink", "downlink"}) j[d]["baud"] = baud;
    const std::string scen = dir + "/reference_" + std::to_string(baud) + ".json";
    write_file(scen, j.dump(2));
    const double half = 0.5 * baud / 10.0;  // [B] half of one second of the line
    for (const char* traj : {"circle", "square"}) {
      const std::string name = std::string(traj) + "_" + std::to_string(baud);
      const std::string log = dir + "/" + name + ".glog";
      const TxRun r = tx_emulate(dir, {"--traj", traj, "--scenario", scen, "--log", log}, name);
      ASSERT_EQ(r.out.status.code, 0) << name << ": " << r.out.err;
      EXPECT_EQ(r.summary.at("outcome"), "completed") << name;
      const nlohmann::json& link = r.summary.at("link");
      const auto tx = link.at("tx_peak_1s_bytes").get<double>();
      const auto rx = link.at("rx_peak_1s_bytes").get<double>();
      const LogContents lc = read_log(log);
      const auto tx_frames = static_cast<double>(peak_1s_of_frames(lc.tx));
      const auto rx_frames = static_cast<double>(peak_1s_of_frames(lc.rx));
      std::printf(
          "[ figures  ] %s: worst 1 s ground -> robot %.1f %% (frames %.1f %%), robot -> ground "
          "%.1f %% (frames %.1f %%)\n",
          name.c_str(), 50.0 * tx / half, 50.0 * tx_frames / half, 50.0 * rx / half,
          50.0 * rx_frames / half);
      EXPECT_GT(tx, 0.0) << name;
      EXPECT_GT(rx, 0.0) << name;
      EXPECT_LE(tx, half) << name << ": ground -> robot";
      EXPECT_LE(rx, half) << name << ": robot -> ground";
      // The frames' count puts a whole frame at the time it completed, so it may exceed the
      // bytes' own by one frame (a telemetry frame takes 73 ms at 9600 baud) but no more.
      EXPECT_LE(std::abs(tx_frames - tx), 176.0) << name;
      EXPECT_LE(std::abs(rx_frames - rx), 176.0) << name;
    }
  }
}

TEST(TxEmulate, EmuSaysAScenariosControlPeriodIsNotItsOwn) {
  // Over a port the emulated robot runs the control period the ground's SET_PARAMS gives it;
  // a scenario's control_period_ms is what in-process runs (tx --emulate, bench) tell theirs.
  // `ground emu` used to ignore it silently: now it warns, before it opens anything (here the
  // port does not exist: exit 3).
  const std::string dir = test_dir();
  write_file(dir + "/p20.json", R"({"description": "50 Hz", "control_period_ms": 20})");
  const RunOutput r =
      run({kGround, "emu", "--port", dir + "/nothing", "--scenario", dir + "/p20.json"},
          dir + "/emu.out", dir + "/emu.err", 60s);
  EXPECT_EQ(r.status.code, 3) << r.err;
  EXPECT_THAT(r.err, HasSubstr("control_period_ms 20 applies to in-process runs only"));
  EXPECT_THAT(r.err, HasSubstr("the period the ground's SET_PARAMS gives it"));
  // Without it, nothing of the kind.
  const RunOutput plain =
      run({kGround, "emu", "--port", dir + "/nothing"}, dir + "/p.out", dir + "/p.err", 60s);
  EXPECT_EQ(plain.status.code, 3) << plain.err;
  EXPECT_THAT(plain.err, ::testing::Not(HasSubstr("control_period_ms")));
}

}  // namespace
}  // namespace ground::itest
