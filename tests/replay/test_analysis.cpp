// analyze_log() and RunAnalyzer on synthetic logs made with the real codec, with every number
// worked out by hand (synth_log.hpp describes the run).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "ground/analysis.hpp"
#include "ground/error.hpp"
#include "synth_log.hpp"

namespace ground {
namespace {

using ::testing::HasSubstr;
using testing::LineRun;
using testing::synth_line_run;

// The hand-worked run: C 20 mm beside the reference for t < 1 s, then 5 mm; L = 0.125 m,
// alpha2 = eta = 0.12 (g211 = 1), Phi = 0.48 I (G222 = Phi / alpha2 = 4 I); telemetry every
// 20 ms at trajectory times 0 .. 9.98 s (500 frames), 5 READY frames before, 1 STOPPED after.
LineRun hand_run() {
  LineRun r;
  r.offset_m = [](double t) { return t < 1.0 ? 0.02 : 0.005; };
  r.saturated = [](std::size_t j) { return j % 10 == 0; };
  r.volts_right = [](std::size_t j) { return j == 300 ? -2.25 : 1.0; };
  r.rtt_ms = [](std::size_t k) { return 5.0 + static_cast<double>(k); };
  r.skip_seq_at = 250;
  r.resend_from = 100;
  return r;
}

TEST(RunAnalyzer, WorstOneSecondWindowOfEachDirection) {
  // Bytes at t = 0, 0.5, 1.0, 1.2 s (100, 100, 100, 50 B sent; 10 B received at 0 and 2.5 s). A
  // window holds the records in (t - 1 s, t]: ending at 1.0 s it has 0.5 and 1.0 (200 B, the one
  // at 0 is just out), ending at 1.2 s 0.5, 1.0 and 1.2 (250 B): the worst. Received: 10 B.
  RunAnalyzer a;
  const std::vector<std::uint8_t> zeros(100, 0);  // empty frames: counted, never decoded
  const std::span<const std::uint8_t> b(zeros);
  a.tx(0, b.first(100));
  a.rx(0, b.first(10));
  a.tx(500'000, b.first(100));
  a.tx(1'000'000, b.first(100));
  a.tx(1'200'000, b.first(50));
  a.rx(2'500'000, b.first(10));
  const RunSummary s = a.summary();
  EXPECT_EQ(s.tx_bytes, 350u);
  EXPECT_EQ(s.tx_peak_1s_bytes, 250u);
  EXPECT_EQ(s.rx_peak_1s_bytes, 10u);
  EXPECT_EQ(s.to_json()["link"]["tx_peak_1s_bytes"], 250);
}

TEST(AnalyzeLog, HandWorkedLineRun) {
  const std::vector<std::uint8_t> log = synth_line_run(hand_run());
  const LogAnalysis a =
      analyze_log(log, "hand.glog", analyzer_options_for(testing::line_header(hand_run())));
  const RunSummary& s = a.summary;
  // 5 READY + 500 RUNNING + 1 STOPPED.
  EXPECT_EQ(s.telemetry, 506u);
  EXPECT_EQ(a.points.size(), 506u);
  // After settling (t >= 2 s): frames j = 100 .. 499, 400 of them, each 5 mm off.
  EXPECT_EQ(s.err_samples, 400u);
  EXPECT_NEAR(s.rms_err_m, 0.005, 1e-12);
  EXPECT_NEAR(s.max_err_m, 0.005, 1e-12);
  EXPECT_NEAR(s.rms_err_robot_m, 0.005, 1e-12);
  // Last frame at or above the 10 mm threshold: t = 0.98 s; convergence is the first frame
  // after it, from which the error stays below (metrics.hpp): t = 1.00 s.
  ASSERT_TRUE(s.converge_s.has_value());
  EXPECT_NEAR(*s.converge_s, 1.00, 1e-12);
  // J = int (e' G2 e + u' U2 u) dt with pdot error 0 and pt = (0, e):
  //   e' G2 e = |G222 pt|^2 = 16 e^2, u' U2 u = alpha2^2 |G222 pt / alpha2|^2 = 16 e^2 -> 32 e^2.
  //   e = 20 mm: 0.0128; e = 5 mm: 0.0008. Trapezoid on the 20 ms grid:
  //   0.0128 * 0.98 + (0.0128 + 0.0008) / 2 * 0.02 + 0.0008 * (9.98 - 1.0)
  //   = 0.012544 + 0.000136 + 0.007184 = 0.019864.
  ASSERT_TRUE(s.h2_cost.has_value());
  EXPECT_NEAR(*s.h2_cost, 0.019864, 1e-9);
  EXPECT_EQ(s.controller, "h2");
  EXPECT_NEAR(s.lookahead_m, 0.125, 1e-12);
  // Reference: samples 0 .. 500 (10 s / 20 ms + 1), the batch at 100 sent twice (5 samples).
  EXPECT_EQ(s.setpoint_samples, 501u);
  EXPECT_NEAR(s.traj_duration_s, 10.0, 1e-12);
  EXPECT_EQ(s.retransmitted_samples, 5u);
  EXPECT_EQ(s.segments, 1u);
  // PINGs at j = 50, 100, ..., 450 (9), answered after 5, 6, ..., 13 ms:
  // p50 = 9; p95: rank 0.95 * 8 = 7.6 -> 12 + 0.6 * (13 - 12) = 12.6; max 13.
  ASSERT_EQ(s.rtt_ms.size(), 9u);
  EXPECT_NEAR(s.rtt_p50_ms, 9.0, 1e-6);
  EXPECT_NEAR(s.rtt_p95_ms, 12.6, 1e-6);
  EXPECT_NEAR(s.rtt_max_ms, 13.0, 1e-6);
  EXPECT_EQ(s.rx_seq_gaps, 1u);  // one header sequence number left out after frame 250
  EXPECT_EQ(s.rx_decoder.crc_errors, 0u);
  // j % 10 == 0 saturated: 50 of the 500 RUNNING frames.
  EXPECT_NEAR(s.saturated_pct, 10.0, 1e-12);
  EXPECT_NEAR(s.peak_volts, 2.25, 1e-12);
  EXPECT_EQ(s.events, 2u);  // STARTED, TRAJ_DONE
  EXPECT_EQ(s.watchdog_stops, 0u);
  EXPECT_TRUE(s.traj_done);
  EXPECT_TRUE(s.stopped);
  // The log itself.
  EXPECT_FALSE(a.parse.torn_tail);
  EXPECT_EQ(a.parse.corrupt_records, 0u);
  ASSERT_EQ(a.notes.size(), 1u);
  EXPECT_EQ(a.notes[0]["text"], "synthetic run done");
  EXPECT_FALSE(a.recorded_summary.has_value());
  EXPECT_EQ(a.period_ms, 20u);
  // The reference at a telemetry frame: j = 200 (t = 4 s) -> p_r = (0.4, 0), C = (0.4, 0.005).
  const TelemetryPoint& p = a.points[5 + 200];
  ASSERT_TRUE(p.has_ref);
  EXPECT_NEAR(p.ref_x, 0.4, 1e-9);
  EXPECT_NEAR(p.ref_y, 0.0, 1e-12);
  EXPECT_NEAR(p.cx, 0.4, 1e-9);
  EXPECT_NEAR(p.cy, 0.005, 1e-12);
  EXPECT_NEAR(p.err_m, 0.005, 1e-9);
  EXPECT_FALSE(a.points[0].has_ref);  // READY: no reference yet
  EXPECT_EQ(p.session, 1u);           // after the one HELLO_ACK
}

TEST(AnalyzeLog, SummaryNoteIsSeparatedFromNotes) {
  LineRun r = hand_run();
  std::vector<std::uint8_t> log = synth_line_run(r);
  const nlohmann::json summary = {{"summary", {{"outcome", "completed"}}}};
  const std::string text = summary.dump();
  runlog::append_record(log, runlog::RecordKind::kNote, 99'000'000,
                        std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
  const LogAnalysis a = analyze_log(log, "n.glog", {});
  ASSERT_TRUE(a.recorded_summary.has_value());
  EXPECT_EQ((*a.recorded_summary)["outcome"], "completed");
  EXPECT_EQ(a.notes.size(), 1u);
  EXPECT_EQ(a.note_records, 2u);
}

TEST(AnalyzeLog, TornTailIsIgnoredAndTheRestSummarised) {
  const std::vector<std::uint8_t> full = synth_line_run(hand_run());
  const LogAnalysis whole = analyze_log(full, "full.glog", {});
  // Cut the file 7 bytes into its last record (the trailing NOTE): that record is torn.
  std::vector<std::uint8_t> cut(full.begin(), full.end() - 20);
  const LogAnalysis a = analyze_log(cut, "cut.glog", {});
  EXPECT_TRUE(a.parse.torn_tail);
  EXPECT_GT(a.parse.torn_bytes, 0u);
  EXPECT_EQ(a.parse.corrupt_records, 0u);
  EXPECT_TRUE(a.notes.empty());                             // the note was the torn record
  EXPECT_EQ(a.summary.telemetry, whole.summary.telemetry);  // everything before it is there
  EXPECT_EQ(a.summary.rms_err_m, whole.summary.rms_err_m);
}

TEST(AnalyzeLog, CorruptRecordInTheMiddleIsSkippedAndCounted) {
  const std::vector<std::uint8_t> full = synth_line_run(hand_run());
  const LogAnalysis whole = analyze_log(full, "full.glog", {});
  std::vector<std::uint8_t> bad = full;
  bad[bad.size() / 2] ^= 0xFF;  // inside some record of the running part
  const LogAnalysis a = analyze_log(bad, "bad.glog", {});
  EXPECT_EQ(a.parse.corrupt_records, 1u);
  EXPECT_FALSE(a.parse.torn_tail);
  EXPECT_EQ(a.parse.records + 1, whole.parse.records);
  // One record's bytes are missing: at most the two frames it touched are lost.
  EXPECT_LE(
      whole.summary.rx_frames - a.summary.rx_frames + whole.summary.tx_frames - a.summary.tx_frames,
      2u);
  EXPECT_GT(a.summary.err_samples, 390u);
}

// Offsets of every record of a log.
std::vector<std::size_t> record_offsets(const std::vector<std::uint8_t>& log) {
  runlog::Parser p(log, "offsets");
  std::vector<std::size_t> out;
  while (const auto r = p.next()) out.push_back(r->offset);
  return out;
}

TEST(AnalyzeLog, DamagedLengthOrSyncInTheMiddleIsCorruptionNotATornTail) {
  const std::vector<std::uint8_t> full = synth_line_run(hand_run());
  const std::vector<std::size_t> at = record_offsets(full);
  ASSERT_GT(at.size(), 1000u);
  // The high byte of a length in the middle: the record now claims to run past the end of the
  // file, but valid records follow, so it is one corrupt record, and everything after it is read.
  std::vector<std::uint8_t> len = full;
  len[at[at.size() / 2] + 3] ^= 0xF0;
  const LogAnalysis a = analyze_log(len, "len.glog", {});
  EXPECT_FALSE(a.parse.torn_tail);
  EXPECT_EQ(a.parse.corrupt_records, 1u);
  EXPECT_EQ(a.parse.records, at.size() - 1);
  // A damaged sync byte: the same.
  std::vector<std::uint8_t> sync = full;
  sync[at[at.size() / 3]] = 0x00;
  const LogAnalysis b = analyze_log(sync, "sync.glog", {});
  EXPECT_FALSE(b.parse.torn_tail);
  EXPECT_EQ(b.parse.corrupt_records, 1u);
  EXPECT_EQ(b.parse.records, at.size() - 1);
}

TEST(AnalyzeLog, NamedErrorsForWhatIsNotALog) {
  const std::vector<std::uint8_t> text = {'h',  'e', 'l', 'l', 'o', ' ', 'w', 'o', 'r', 'l', 'd',
                                          '\n', 'x', 'x', 'x', 'x', 'x', 'x', 'x', 'x', 'x', 'x'};
  try {
    analyze_log(text, "notes.txt", {});
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("notes.txt: not a ground run log (bad magic)"));
  }
  std::vector<std::uint8_t> newer = synth_line_run(hand_run());
  newer[8] = 3;  // version 3, little-endian at offset 8
  try {
    analyze_log(newer, "new.glog", {});
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_THAT(
        e.what(),
        HasSubstr("new.glog: run log format version 3 is newer than this tool reads (up to 2)"));
  }
}

TEST(AnalyzerOptionsFor, ReadsSettleAndCrossWeightFromTheHeader) {
  // As `ground tx` writes them: session.settle_s and gains.h2.G212 (2x2, row-major).
  const nlohmann::json h = {{"session", {{"settle_s", 3.5}}},
                            {"gains", {{"h2", {{"G212", {{0.1, 0.2}, {0.3, 0.4}}}}}}}};
  const AnalyzerOptions o = analyzer_options_for(h);
  EXPECT_EQ(o.settle_s, 3.5);
  EXPECT_EQ(o.g212(0, 1), 0.2);
  EXPECT_EQ(o.g212(1, 0), 0.3);
  EXPECT_TRUE(o.keep_points);
  // Absent or malformed: the defaults (2 s, zero).
  const AnalyzerOptions d = analyzer_options_for({{"gains", {{"h2", {{"G212", "bad"}}}}}});
  EXPECT_EQ(d.settle_s, 2.0);
  EXPECT_TRUE(d.g212.isZero());
}

}  // namespace
}  // namespace ground
