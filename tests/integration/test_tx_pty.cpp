// `ground emu --pty` and `ground tx --port <its pty>` as two separate processes, talking
// through the kernel's tty layer in real time (115200 baud pacing): a complete run, a second
// tx refused while the first holds the port, the emulator killed mid-run, Ctrl-C (STOP, and
// ESTOP on a second Ctrl-C), and kill -9 of tx (the log up to the last flush, torn tails).
//
// The trajectory is a short circle, radius 0.3 m at 0.25 m/s: 2 pi 0.3 / 0.25 = 7.54 s of
// cruise plus ramps of T_r = 1.5 V / a = 1.5 s in total, 9.04 s of reference.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <signal.h>

#include <cmath>
#include <regex>
#include <sstream>
#include <thread>

#include "firmware/fw_config.h"
#include "ground/emu/robot.hpp"
#include "ground/runlog.hpp"
#include "itest.hpp"
#include "log_util.hpp"

namespace ground::itest {
namespace {

using ::testing::HasSubstr;

const std::vector<std::string> kCircle = {"--traj", "circle", "--radius", "0.3", "--speed", "0.25"};
constexpr double kCircleDuration = 9.04;  // [s] see above

std::vector<std::string> tx_args(const std::string& port, const std::string& log,
                                 std::vector<std::string> extra = {}) {
  std::vector<std::string> a{kGround, "tx"};
  a.insert(a.end(), kCircle.begin(), kCircle.end());
  a.insert(a.end(), {"--port", port, "--log", log});
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

bool contains(const std::string& s, const std::string& what) {
  return s.find(what) != std::string::npos;
}

// Waits for a line on tx's stderr (session notes are plain lines when stderr is not a tty).
bool wait_err(Process& p, const std::string& what, std::chrono::milliseconds timeout = 10s) {
  return p.wait_for_err([&](const std::string& s) { return contains(s, what); }, timeout);
}

// The emulator's final statistics line: "... rx N B, tx M B ...".
std::uint64_t emu_rx_bytes(const std::string& err) {
  std::smatch m;
  const std::regex re("rx ([0-9]+) B, tx ([0-9]+) B");
  if (!std::regex_search(err, m, re)) return ~0ull;
  return std::stoull(m[1].str());
}

// The emulator's truth log: its TRUTH records, decoded.
std::vector<emu::Truth> read_truth(const std::string& path) {
  std::vector<emu::Truth> out;
  const std::vector<std::uint8_t> bytes = runlog::read_file(path);
  runlog::Parser p(bytes, path);
  while (const auto r = p.next()) {
    if (r->kind != runlog::RecordKind::kTruth) continue;
    emu::Truth t;
    EXPECT_TRUE(emu::decode_truth(r->payload, t));
    out.push_back(t);
  }
  EXPECT_FALSE(p.stats().torn_tail);
  EXPECT_EQ(p.stats().corrupt_records, 0u);
  return out;
}

// Stops the emulator with Ctrl-C (it must exit 0 within 5 s) and returns its stderr.
std::string stop_emulator(Emulator& emu) {
  emu.proc.signal(SIGINT);
  const auto st = emu.proc.wait_for(5s);
  EXPECT_TRUE(st.has_value()) << "ground emu ignored SIGINT";
  if (st) {
    EXPECT_TRUE(st->exited && st->code == 0) << st->str();
  }
  return emu.proc.err();
}

// The EVENT frames received.
std::vector<wire::Event> events(const LogContents& log) {
  std::vector<wire::Event> out;
  for (const auto& f : log.rx) {
    if (const auto* e = std::get_if<wire::Event>(&f.frame.msg)) out.push_back(*e);
  }
  return out;
}

std::optional<wire::Telemetry> last_telemetry(const LogContents& log) {
  for (auto it = log.rx.rbegin(); it != log.rx.rend(); ++it) {
    if (const auto* t = std::get_if<wire::Telemetry>(&it->frame.msg)) return *t;
  }
  return std::nullopt;
}

// ---- 1. a complete run ----------------------------------------------------------------------

TEST(TxOverPty, CircleCompletesWithSmallErrorAndCleanLink) {
  const std::string dir = test_dir();
  Emulator emu = start_emulator(dir, {"--truth-log", dir + "/truth.glog"});
  ASSERT_FALSE(emu.pty.empty());
  const std::string log_path = dir + "/run.glog";
  Process tx =
      Process::spawn(tx_args(emu.pty, log_path, {"--json"}), dir + "/tx.out", dir + "/tx.err");

  // While it runs, a second tx on the same port is refused (busy, naming the holder) and
  // sends nothing: the first run's link stays clean (checked below: no CRC errors, and the
  // emulator received exactly the bytes the first tx logged).
  ASSERT_TRUE(wait_err(tx, "START acknowledged")) << tx.err();
  const RunOutput second =
      run(tx_args(emu.pty, dir + "/second.glog"), dir + "/second.out", dir + "/second.err", 10s);
  EXPECT_EQ(second.status.code, 3) << second.status.str() << "\n" << second.err;
  EXPECT_THAT(second.err, HasSubstr("ground: error: serial " + emu.pty +
                                    ": busy: another process has it open exclusively"));
  EXPECT_THAT(second.err, HasSubstr("pid " + std::to_string(tx.pid()) + " (ground)"));

  const auto st = tx.wait_for(30s);
  ASSERT_TRUE(st.has_value()) << "tx did not finish in 30 s:\n" << tx.err();
  EXPECT_TRUE(st->exited && st->code == 0) << st->str() << "\n" << tx.err();
  const std::string emu_err = stop_emulator(emu);

  AnalyzerOptions opt;
  opt.settle_s = 2.0;  // tx's default --settle, so the numbers compare with its own
  const LogContents log = read_log(log_path, opt);
  EXPECT_EQ(log.stats.corrupt_records, 0u);
  EXPECT_FALSE(log.stats.torn_tail);
  EXPECT_EQ(log.header.at("port"), emu.pty);
  EXPECT_EQ(log.header.at("time_base"), "monotonic");
  const RunSummary& s = log.summary;

  // Tracking. Bound: rms <= 1 mm and max <= 3 mm after the 2 s settling time. The nominal
  // scenario is the exact model with ideal sensors; in-process the same circle gives rms
  // 0.18 mm, max 0.62 mm (quantised encoders and the 20 ms setpoint interpolation). The real-
  // time path changes only when bytes arrive: the reference is time-stamped in robot time and
  // buffered 0.5 s ahead, and the plant and firmware step in the emulator's own 1 kHz time, so
  // tracking must stay at that level; the factor of about 5 is margin, not expected slack. A
  // timing bug (an underrun, a stalled plant, a misplaced reference) gives centimetres.
  EXPECT_LE(s.rms_err_m, 1.0e-3);
  EXPECT_LE(s.max_err_m, 3.0e-3);
  EXPECT_GT(s.err_samples, 300u);  // (9.04 - 2) s / 20 ms = 352 telemetry frames after settling
  // The robot's own report of the error agrees with the recomputation from its pose.
  EXPECT_NEAR(s.rms_err_robot_m, s.rms_err_m, 0.2e-3);

  // The link: nothing corrupted or lost on a clean pty.
  EXPECT_EQ(s.rx_decoder.crc_errors, 0u);
  EXPECT_EQ(s.rx_decoder.cobs_errors, 0u);
  EXPECT_EQ(s.rx_decoder.short_frames, 0u);
  EXPECT_EQ(s.rx_unpack_errors, 0u);
  EXPECT_EQ(s.rx_seq_gaps, 0u);
  EXPECT_EQ(log.rx_count(RL_MSG_NACK), 0u);
  // The emulator's boot EVENT RESET, sent before tx opened the pty, is kept (PROTOCOL.md 8.1):
  // it is the first frame of the log, whole (before, the open flushed it, sometimes half of it,
  // which was one COBS error).
  ASSERT_FALSE(log.rx.empty());
  const auto* boot = std::get_if<wire::Event>(&log.rx.front().frame.msg);
  ASSERT_NE(boot, nullptr) << "first frame received is not an EVENT";
  EXPECT_EQ(boot->code, RL_EV_RESET);

  // Telemetry count: the robot sends one every telemetry_period_ms (robot.json: 20 ms, as
  // uploaded in SET_PARAMS) of its clock, from one period after the HELLO_ACK. None lost, so
  // the count is the robot-clock span / period + 1 exactly, and the robot clock (the emulator's
  // real-time clock) spans the host-clock span within 2 %.
  ASSERT_GE(log.tx_count(RL_MSG_SET_PARAMS), 1u);
  const auto& params =
      std::get<wire::SetParams>(std::find_if(log.tx.begin(), log.tx.end(), [](const TimedFrame& f) {
                                  return f.frame.type == RL_MSG_SET_PARAMS;
                                })->frame.msg);
  const double period_s = params.raw.telemetry_period_ms / 1000.0;
  EXPECT_EQ(params.raw.telemetry_period_ms, 20);
  std::vector<const TimedFrame*> tm;
  for (const auto& f : log.rx) {
    if (f.frame.type == RL_MSG_TELEMETRY) tm.push_back(&f);
  }
  ASSERT_GE(tm.size(), 2u);
  const auto& first = std::get<wire::Telemetry>(tm.front()->frame.msg);
  const auto& last = std::get<wire::Telemetry>(tm.back()->frame.msg);
  const double robot_span_s = last.robot_time_s - first.robot_time_s;
  const double host_span_s = static_cast<double>(tm.back()->t_us - tm.front()->t_us) / 1e6;
  EXPECT_EQ(static_cast<double>(tm.size()), std::round(robot_span_s / period_s) + 1);
  EXPECT_NEAR(host_span_s, robot_span_s, 0.02 * robot_span_s);
  EXPECT_EQ(s.telemetry, tm.size());
  // The run covered the whole reference: at least 9.04 s / 20 ms = 452 frames.
  EXPECT_GE(s.telemetry, 452u);
  EXPECT_LE(s.telemetry, static_cast<std::uint64_t>(s.duration_s / period_s) + 2);

  // The reference: every sample once, ceil(9.04 / 0.02) + 1 = 453, one segment, done, stopped.
  EXPECT_NEAR(s.traj_duration_s, kCircleDuration, 1e-9);
  EXPECT_EQ(s.setpoint_samples, 453u);
  EXPECT_EQ(s.segments, 1u);
  EXPECT_TRUE(s.traj_done);
  EXPECT_TRUE(s.stopped);
  EXPECT_EQ(s.watchdog_stops + s.underruns + s.estops, 0u);
  EXPECT_EQ(last.state, RL_ST_STOPPED);

  // The summary tx printed (--json) is the one it logged, and it agrees with this
  // recomputation from the raw bytes.
  const nlohmann::json printed = nlohmann::json::parse(tx.out());
  const nlohmann::json* logged = log.final_summary();
  ASSERT_NE(logged, nullptr);
  EXPECT_EQ(printed, *logged);
  EXPECT_EQ(printed.at("outcome"), "completed");
  EXPECT_EQ(printed.at("telemetry_frames"), s.telemetry);
  EXPECT_NEAR(printed.at("tracking").at("rms_err_m").get<double>(), s.rms_err_m, 1e-12);
  EXPECT_EQ(printed.at("link").at("crc_errors"), 0);

  // The emulator's side: it received exactly the bytes tx logged as sent.
  EXPECT_EQ(emu_rx_bytes(emu_err), s.tx_bytes) << emu_err;
  EXPECT_THAT(emu_err, HasSubstr("1 client(s)"));
  // Its truth: the true controlled point against the firmware's reference. The estimate
  // drifts from the truth with the encoder quantisation, so the bound is looser than above
  // (in-process: true rms 0.78 mm, max 1.20 mm over the whole reference).
  const std::vector<emu::Truth> truth = read_truth(dir + "/truth.glog");
  RunningStats true_err;
  for (const auto& t : truth) {
    if (t.has_ref) true_err.add(std::hypot(t.cx - t.ref_x, t.cy - t.ref_y));
  }
  EXPECT_GT(true_err.count(), 800u);  // 9.04 s at one truth sample per 10 ms: ~904
  EXPECT_LE(true_err.rms(), 2.0e-3);
  EXPECT_LE(true_err.max(), 5.0e-3);
  // At the end the robot is at rest (STOPPED means below the firmware's FW_REST_* thresholds).
  ASSERT_FALSE(truth.empty());
  EXPECT_LT(std::abs(truth.back().v), FW_REST_SPEED_MPS);
  EXPECT_LT(std::abs(truth.back().omega), FW_REST_RATE_RADPS);
  std::printf(
      "[ figures  ] rms %.3f mm, max %.3f mm (true rms %.3f mm, max %.3f mm), %llu telemetry, rtt "
      "p50 %.1f ms\n",
      s.rms_err_m * 1e3, s.max_err_m * 1e3, true_err.rms() * 1e3, true_err.max() * 1e3,
      static_cast<unsigned long long>(s.telemetry), s.rtt_p50_ms);
}

// ---- 3b. the emulator killed mid-run ------------------------------------------------------------

TEST(TxOverPty, EmulatorKilledMidRunExits3WithAClosedLog) {
  const std::string dir = test_dir();
  Emulator emu = start_emulator(dir);
  ASSERT_FALSE(emu.pty.empty());
  const std::string log_path = dir + "/run.glog";
  Process tx = Process::spawn(tx_args(emu.pty, log_path, {"--reopen-for", "0.5"}), dir + "/tx.out",
                              dir + "/tx.err");
  ASSERT_TRUE(wait_err(tx, "robot event: started")) << tx.err();
  std::this_thread::sleep_for(1s);
  ASSERT_TRUE(tx.running());

  const auto t_kill = std::chrono::steady_clock::now();
  emu.proc.kill9();
  // Within its timeout: the link timeout (1 s; here the pty hangs up at once) plus
  // --reopen-for 0.5 s, plus 1 s for a loaded host.
  const auto st = tx.wait_for(10s);
  const double took_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_kill).count();
  ASSERT_TRUE(st.has_value()) << tx.err();
  EXPECT_TRUE(st->exited && st->code == 3) << st->str() << "\n" << tx.err();
  EXPECT_LT(took_s, 1.0 + 0.5 + 1.0);
  EXPECT_THAT(tx.err(), HasSubstr("link lost: "));
  EXPECT_THAT(tx.err(), HasSubstr("reopen " + emu.pty + " failed: "));
  EXPECT_THAT(tx.err(), HasSubstr("session link lost: link lost and could not be reopened"));

  // The log was closed properly: whole, with its final summary.
  const LogContents log = read_log(log_path);
  EXPECT_FALSE(log.stats.torn_tail);
  EXPECT_EQ(log.stats.corrupt_records, 0u);
  EXPECT_TRUE(log.has_note("link lost: "));
  const nlohmann::json* sum = log.final_summary();
  ASSERT_NE(sum, nullptr);
  EXPECT_EQ(sum->at("outcome"), "link lost");
  EXPECT_EQ(sum->at("exit_code"), 3);
  EXPECT_GT(log.summary.telemetry, 40u);  // > 1 s of running at 50 Hz
  EXPECT_FALSE(log.summary.traj_done);
  std::printf("[ figures  ] tx exited %.3f s after the emulator was killed\n", took_s);
}

// ---- 3b. a silent robot behind a port that stays: --reopen-for honoured; Ctrl-C meanwhile -----

TEST(TxOverPty, SilentRobotIsTriedForTheWholeReopenWindow) {
  // The emulator stopped (SIGSTOP): its pty stays, so every reopen succeeds, but nothing
  // answers. With --reopen-for 4 tx keeps reopening and saying HELLO until 4 s after the loss
  // (1 s of link timeout after the stop): it exits 3 no earlier than 1 + 4 s after SIGSTOP, and
  // no later than 1 + 4 + 1.5 (one more round of HELLOs) + 1 s for a loaded host. Before, it gave
  // up after the first 1.5 s of HELLOs, 2.7 s after the stop.
  const std::string dir = test_dir();
  Emulator emu = start_emulator(dir);
  ASSERT_FALSE(emu.pty.empty());
  Process tx = Process::spawn(tx_args(emu.pty, dir + "/run.glog", {"--reopen-for", "4"}),
                              dir + "/tx.out", dir + "/tx.err");
  ASSERT_TRUE(wait_err(tx, "robot event: started")) << tx.err();
  const auto t_stop = std::chrono::steady_clock::now();
  emu.proc.signal(SIGSTOP);
  const auto st = tx.wait_for(15s);
  const double took_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_stop).count();
  emu.proc.signal(SIGCONT);
  ASSERT_TRUE(st.has_value()) << tx.err();
  EXPECT_TRUE(st->exited && st->code == 3) << st->str() << "\n" << tx.err();
  EXPECT_GE(took_s, 1.0 + 4.0 - 0.1) << tx.err();
  EXPECT_LE(took_s, 1.0 + 4.0 + 1.5 + 1.0) << tx.err();
  EXPECT_THAT(tx.err(), HasSubstr("the robot does not answer HELLO on the reopened link"));
  stop_emulator(emu);
  std::printf("[ figures  ] silent robot: tx exited %.3f s after SIGSTOP (--reopen-for 4)\n",
              took_s);
}

TEST(TxOverPty, LinkLostStatusLineOnceWhileWaitingToReopen) {
  // The emulator killed: its pty is gone, every reopen fails for --reopen-for 5 s. tx's plain
  // status line (stderr not a tty: one every 2 s) says nothing new meanwhile ("link lost", the
  // same figures): it is printed once, not every 2 s.
  const std::string dir = test_dir();
  Emulator emu = start_emulator(dir);
  ASSERT_FALSE(emu.pty.empty());
  Process tx = Process::spawn(tx_args(emu.pty, dir + "/run.glog", {"--reopen-for", "5"}),
                              dir + "/tx.out", dir + "/tx.err");
  ASSERT_TRUE(wait_err(tx, "robot event: started")) << tx.err();
  emu.proc.kill9();
  const auto st = tx.wait_for(15s);
  ASSERT_TRUE(st.has_value()) << tx.err();
  EXPECT_TRUE(st->exited && st->code == 3) << st->str();
  std::size_t lines = 0;
  std::istringstream err(tx.err());
  for (std::string line; std::getline(err, line);)
    if (line.rfind("ground: link lost ", 0) == 0) ++lines;
  EXPECT_EQ(lines, 1u) << tx.err();
}

TEST(TxOverPty, CtrlCWhileTheLinkIsDeadExits130Promptly) {
  // The robot silent for 0.7 s (more than its 0.5 s watchdog), then Ctrl-C: exit 130 at once
  // (within 1 s on a loaded host). Before: STOP retried, the link reopened, HELLO, exit 3 after
  // 2.4 s.
  const std::string dir = test_dir();
  Emulator emu = start_emulator(dir);
  ASSERT_FALSE(emu.pty.empty());
  Process tx =
      Process::spawn(tx_args(emu.pty, dir + "/run.glog"), dir + "/tx.out", dir + "/tx.err");
  ASSERT_TRUE(wait_err(tx, "robot event: started")) << tx.err();
  emu.proc.signal(SIGSTOP);
  std::this_thread::sleep_for(700ms);
  const auto t_int = std::chrono::steady_clock::now();
  tx.signal(SIGINT);
  const auto st = tx.wait_for(10s);
  const double took_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_int).count();
  emu.proc.signal(SIGCONT);
  ASSERT_TRUE(st.has_value()) << tx.err();
  EXPECT_TRUE(st->exited && st->code == 130) << st->str() << "\n" << tx.err();
  EXPECT_LT(took_s, 1.0) << tx.err();
  EXPECT_THAT(tx.err(), HasSubstr("nothing heard from the robot for"));
  stop_emulator(emu);
  std::printf("[ figures  ] Ctrl-C with the robot silent: exit 130 after %.3f s\n", took_s);
}

// ---- 3c. Ctrl-C: STOP, exit 130; a second Ctrl-C: ESTOP
// ------------------------------------------

TEST(TxOverPty, SigintStopsTheRobotAndExits130) {
  const std::string dir = test_dir();
  Emulator emu = start_emulator(dir, {"--truth-log", dir + "/truth.glog"});
  ASSERT_FALSE(emu.pty.empty());
  const std::string log_path = dir + "/run.glog";
  Process tx = Process::spawn(tx_args(emu.pty, log_path), dir + "/tx.out", dir + "/tx.err");
  ASSERT_TRUE(wait_err(tx, "robot event: started")) << tx.err();
  std::this_thread::sleep_for(1500ms);  // ramp done (1.0 s at a = 0.25 m/s^2): cruising at 0.25 m/s
  ASSERT_TRUE(tx.running());

  const std::uint64_t t_int = monotonic_us();
  tx.signal(SIGINT);
  // STOP at 1 m/s^2 from 0.25 m/s: at rest in 0.25 s; then STOPPED is reported.
  const auto st = tx.wait_for(5s);
  ASSERT_TRUE(st.has_value()) << tx.err();
  EXPECT_TRUE(st->exited && st->code == 130) << st->str() << "\n" << tx.err();
  EXPECT_THAT(tx.err(), HasSubstr("interrupted: sending STOP (interrupt again for ESTOP)"));
  const std::string emu_err = stop_emulator(emu);

  const LogContents log = read_log(log_path);
  EXPECT_FALSE(log.stats.torn_tail);
  // tx sent STOP after the interrupt, and no ESTOP.
  const auto stop = std::find_if(log.tx.begin(), log.tx.end(),
                                 [](const TimedFrame& f) { return f.frame.type == RL_MSG_STOP; });
  ASSERT_NE(stop, log.tx.end());
  EXPECT_GE(stop->t_us, t_int);
  EXPECT_EQ(log.tx_count(RL_MSG_ESTOP), 0u);
  // The emulator got it: it received every byte tx sent, and its firmware answered: the STOP
  // ACKed, EVENT STOPPED with cause 0 (a commanded stop, not the watchdog), state STOPPED.
  EXPECT_EQ(emu_rx_bytes(emu_err), log.summary.tx_bytes) << emu_err;
  const bool acked = std::any_of(log.rx.begin(), log.rx.end(), [&](const TimedFrame& f) {
    const auto* a = std::get_if<wire::Ack>(&f.frame.msg);
    return a && a->acked_type == RL_MSG_STOP && a->acked_seq == stop->frame.seq;
  });
  EXPECT_TRUE(acked);
  const auto ev = events(log);
  const bool stopped = std::any_of(ev.begin(), ev.end(), [](const wire::Event& e) {
    return e.code == RL_EV_STOPPED && e.arg == 0;
  });
  EXPECT_TRUE(stopped);
  const auto last = last_telemetry(log);
  ASSERT_TRUE(last.has_value());
  EXPECT_EQ(last->state, RL_ST_STOPPED);
  EXPECT_FALSE(log.summary.traj_done);  // stopped before the end of the reference
  const nlohmann::json* sum = log.final_summary();
  ASSERT_NE(sum, nullptr);
  EXPECT_EQ(sum->at("outcome"), "interrupted");
  EXPECT_EQ(sum->at("exit_code"), 130);
  // And the truth: it was moving, and it is at rest (the firmware's at-rest thresholds,
  // FW_REST_SPEED_MPS and FW_REST_RATE_RADPS, are what STOPPED means).
  const std::vector<emu::Truth> truth = read_truth(dir + "/truth.glog");
  ASSERT_FALSE(truth.empty());
  double vmax = 0;
  for (const auto& t : truth) vmax = std::max(vmax, std::abs(t.v));
  EXPECT_GT(vmax, 0.2);
  EXPECT_LT(std::abs(truth.back().v), FW_REST_SPEED_MPS);
  EXPECT_LT(std::abs(truth.back().omega), FW_REST_RATE_RADPS);
}

TEST(TxOverPty, SecondSigintSendsEstop) {
  const std::string dir = test_dir();
  Emulator emu = start_emulator(dir);
  ASSERT_FALSE(emu.pty.empty());
  const std::string log_path = dir + "/run.glog";
  // A slow STOP (0.1 m/s^2: 2.5 s to rest from 0.25 m/s) leaves time for the second Ctrl-C.
  Process tx = Process::spawn(tx_args(emu.pty, log_path, {"--stop-decel", "0.1"}), dir + "/tx.out",
                              dir + "/tx.err");
  ASSERT_TRUE(wait_err(tx, "robot event: started")) << tx.err();
  std::this_thread::sleep_for(1500ms);
  tx.signal(SIGINT);
  ASSERT_TRUE(wait_err(tx, "STOP acknowledged", 3s)) << tx.err();
  const std::uint64_t t_second = monotonic_us();
  tx.signal(SIGINT);
  const auto st = tx.wait_for(5s);
  ASSERT_TRUE(st.has_value()) << tx.err();
  EXPECT_TRUE(st->exited && st->code == 130) << st->str() << "\n" << tx.err();
  EXPECT_THAT(tx.err(), HasSubstr("ESTOP: motors off"));
  EXPECT_THAT(tx.err(), HasSubstr("ESTOP acknowledged: motors off"));
  stop_emulator(emu);

  const LogContents log = read_log(log_path);
  EXPECT_EQ(log.tx_count(RL_MSG_STOP), 1u);
  // ESTOP went out after the second Ctrl-C and the robot's firmware acknowledged it (it ACKs
  // an ESTOP once the motors are off; tx ends on that ACK, so the robot's later ESTOP
  // telemetry need not be in the log).
  std::vector<std::uint16_t> estop_seqs;
  for (const auto& f : log.tx) {
    if (f.frame.type != RL_MSG_ESTOP) continue;
    EXPECT_GE(f.t_us, t_second);
    estop_seqs.push_back(f.frame.seq);
  }
  ASSERT_FALSE(estop_seqs.empty());
  const bool acked = std::any_of(log.rx.begin(), log.rx.end(), [&](const TimedFrame& f) {
    const auto* a = std::get_if<wire::Ack>(&f.frame.msg);
    return a && a->acked_type == RL_MSG_ESTOP &&
           std::find(estop_seqs.begin(), estop_seqs.end(), a->acked_seq) != estop_seqs.end();
  });
  EXPECT_TRUE(acked);
  const nlohmann::json* sum = log.final_summary();
  ASSERT_NE(sum, nullptr);
  EXPECT_EQ(sum->at("outcome"), "interrupted");
  EXPECT_EQ(sum->at("exit_code"), 130);
}

// ---- 4. kill -9 of tx ---------------------------------------------------------------------------

struct OwnedRecord {
  runlog::RecordKind kind;
  std::uint64_t t_us;
  std::vector<std::uint8_t> payload;
  std::size_t offset;
  bool operator==(const OwnedRecord&) const = default;
};

std::vector<OwnedRecord> all_records(std::span<const std::uint8_t> bytes,
                                     runlog::ParseStats* stats) {
  std::vector<OwnedRecord> out;
  runlog::Parser p(bytes, "log");
  while (const auto r = p.next())
    out.push_back({r->kind, r->t_us, {r->payload.begin(), r->payload.end()}, r->offset});
  if (stats) *stats = p.stats();
  return out;
}

TEST(TxOverPty, KillMinus9LeavesALogReadableToTheLastFlush) {
  const std::string dir = test_dir();
  Emulator emu = start_emulator(dir, {"--truth-log", dir + "/truth.glog"});
  ASSERT_FALSE(emu.pty.empty());
  const std::string log_path = dir + "/run.glog";
  Process tx = Process::spawn(tx_args(emu.pty, log_path), dir + "/tx.out", dir + "/tx.err");
  ASSERT_TRUE(wait_err(tx, "robot event: started")) << tx.err();
  std::this_thread::sleep_for(1500ms);
  ASSERT_TRUE(tx.running());
  const std::uint64_t t_kill = monotonic_us();
  tx.kill9();
  ASSERT_TRUE(tx.status().has_value());
  EXPECT_EQ(tx.status()->signal, SIGKILL);

  // The file as the dead process left it.
  const std::vector<std::uint8_t> bytes = runlog::read_file(log_path);
  runlog::ParseStats stats;
  const std::vector<OwnedRecord> recs = all_records(bytes, &stats);
  // The writer only ever writes whole records with one write(2), and the kernel completes a
  // write the process had started, so SIGKILL leaves no torn tail and nothing corrupt.
  EXPECT_FALSE(stats.torn_tail);
  EXPECT_EQ(stats.corrupt_records, 0u);
  EXPECT_EQ(stats.skipped_bytes, 0u);
  ASSERT_FALSE(recs.empty());
  // Readable up to the last flush: records are written at least every 100 ms (when a record
  // arrives or the 200 ms status tick comes, whichever is first; telemetry comes every 20 ms),
  // so the newest record is at most ~120 ms older than the kill; 300 ms allows for a loaded host.
  const std::uint64_t newest = recs.back().t_us;
  EXPECT_LE(newest, t_kill);
  EXPECT_LT(t_kill - newest, 300'000u)
      << "newest record " << (t_kill - newest) / 1000 << " ms before the kill";
  // Everything up to then decodes: the handshake, START, telemetry of about 1.5 s, no summary.
  const LogContents log = parse_log(bytes, log_path);
  EXPECT_EQ(log.tx_count(RL_MSG_START), 1u);
  EXPECT_GT(log.summary.telemetry, 60u);
  EXPECT_EQ(log.summary.rx_decoder.crc_errors, 0u);
  EXPECT_EQ(log.final_summary(), nullptr);
  std::printf(
      "[ figures  ] after kill -9 the newest record is %.1f ms older than the kill (%zu records)\n",
      static_cast<double>(t_kill - newest) / 1000.0, recs.size());

  // A torn final record is detected and never misread: cut the real file at every byte of its
  // last three records. The parser must deliver exactly the whole records before the cut,
  // identical, and report a torn tail of the remaining bytes iff the cut is inside a record.
  ASSERT_GE(recs.size(), 4u);
  const std::size_t from = recs[recs.size() - 3].offset;
  for (std::size_t cut = from; cut < bytes.size(); ++cut) {
    runlog::ParseStats cs;
    const std::vector<OwnedRecord> got = all_records(std::span(bytes).first(cut), &cs);
    std::size_t whole = 0, end_of_whole = 0;
    for (const auto& r : recs) {
      const std::size_t end = r.offset + runlog::kRecordOverhead + r.payload.size();
      if (end <= cut) {
        ++whole;
        end_of_whole = end;
      }
    }
    ASSERT_EQ(got.size(), whole) << "cut at " << cut;
    EXPECT_TRUE(std::equal(got.begin(), got.end(), recs.begin())) << "cut at " << cut;
    EXPECT_EQ(cs.torn_tail, cut != end_of_whole) << "cut at " << cut;
    EXPECT_EQ(cs.torn_bytes, cut - end_of_whole) << "cut at " << cut;
    EXPECT_EQ(cs.corrupt_records, 0u) << "cut at " << cut;
  }

  // The robot, left without its ground station, stops by its own watchdog (500 ms without a
  // frame) and comes to rest: the emulator's truth shows it.
  std::this_thread::sleep_for(1500ms);
  stop_emulator(emu);
  const std::vector<emu::Truth> truth = read_truth(dir + "/truth.glog");
  ASSERT_FALSE(truth.empty());
  EXPECT_LT(std::abs(truth.back().v), 1e-3);
}

}  // namespace
}  // namespace ground::itest
