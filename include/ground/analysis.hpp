// Analysis of a run from the bytes that crossed the link: what `ground tx` reports at the end
// and what `ground replay` reports from a log, computed by the same code from the same bytes.
//
// Everything is recovered from the frames themselves: the robot parameters (L) from SET_PARAMS,
// the gains from SET_GAINS, the reference from the SETPOINTS samples (interpolated exactly as
// the firmware does, see derived_trajectory.hpp), round trips from PING/PONG pairs, events and
// telemetry from the robot. Nothing is taken from the tool's own idea of what it sent.
#pragma once

#include <cstdint>
#include <deque>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "ground/metrics.hpp"
#include "ground/runlog.hpp"
#include "ground/stats.hpp"
#include "ground/wire.hpp"

namespace ground {

// One telemetry frame and the reference at its trajectory time.
struct TelemetryPoint {
  double t_s = 0;                 // host time since the first byte of the run [s]
  wire::Telemetry tm;             // as received
  bool has_ref = false;           // a reference sample covers tm.traj_time_s (state RUNNING)
  double ref_x = 0, ref_y = 0;    // p_r [m]
  double ref_vx = 0, ref_vy = 0;  // pdot_r [m/s]
  double cx = 0, cy = 0;          // estimated controlled point C = A + L (cos, sin) [m]
  double cvx = 0, cvy = 0;        // its velocity J(theta) nu [m/s]
  double err_m = 0;               // |C - p_r| recomputed [m] (valid when has_ref)
  // HELLO_ACKs received before this frame. The robot's pose estimate restarts at the origin at
  // each accepted HELLO (PROTOCOL.md 7.7), so poses of different sessions are in different frames.
  std::uint32_t session = 0;
};

// A timed happening of the run for plots (kept with the points, options.keep_points):
// kind "resend" (a SETPOINTS frame carried samples already sent; count = how many),
// "robot_event" (an EVENT frame; text = its name, e.g. "underrun stop"), "frames_lost" (a gap
// in the robot's frame sequence before this frame; count = frames missing).
struct RunEvent {
  double t_s = 0;  // host time since the first byte of the run [s]
  std::string kind, text;
  std::uint64_t count = 1;
};

// Told of each telemetry point and event as the analyzer makes them, whatever keep_points says
// (the live view, ground/live_feed.hpp). Called from RunAnalyzer::tx/rx; must not call back.
class RunObserver {
 public:
  virtual ~RunObserver() = default;
  virtual void on_point(const TelemetryPoint& p) = 0;
  virtual void on_event(const RunEvent& e) = 0;
};

// The link as the bytes show it so far, cheap at any time (for a live display).
struct LiveLink {
  std::optional<double> rtt_ms;      // the last PING round trip [ms]
  unsigned buffer_fill = 0;          // setpoint slots in use, last telemetry (capacity - free)
  unsigned buffer_capacity = 0;      // from HELLO_ACK (0 before it)
  std::uint64_t crc_errors = 0;      // robot -> ground frames with a bad CRC
  std::uint64_t framing_errors = 0;  // other rejected frames (COBS, short, oversize, ...)
  std::uint64_t lost_frames = 0;     // robot -> ground sequence gaps
  std::uint64_t resent_samples = 0;  // setpoint samples sent more than once
  std::uint64_t rx_bytes = 0, tx_bytes = 0;
};

struct AnalyzerOptions {
  double settle_s = 2.0;               // [s] error statistics count from this trajectory time on
  double converge_threshold_m = 0.01;  // [m] convergence: error stays below this
  // H2 weights for the cost J (paper eq. 3.1) beyond what SET_GAINS carries: the cross weight
  // G_212 (the wire has only alpha_2, eta = alpha_2 g_211 and Phi = alpha_2 G_222).
  Eigen::Matrix2d g212 = Eigen::Matrix2d::Zero();
  bool keep_points = true;  // keep every TelemetryPoint (plots, CSV)
};

struct RunSummary {
  double duration_s = 0;               // host time from first to last byte [s]
  double traj_duration_s = 0;          // reference length (last sample time) [s]
  std::uint64_t telemetry = 0;         // TELEMETRY frames
  std::uint64_t setpoint_samples = 0;  // distinct samples streamed
  std::uint64_t segments = 0;          // START count (1, or more after resumes)
  // Tracking error of C recomputed from the pose estimate against the streamed reference,
  // while RUNNING and from settle_s of trajectory time on.
  double rms_err_m = 0, max_err_m = 0;
  std::uint64_t err_samples = 0;
  double rms_err_robot_m = 0, max_err_robot_m = 0;  // as the robot reports it, same window
  std::optional<double> converge_s;  // trajectory time after which err stays < threshold
  // H2 cost J of paper eq. 3.1 over the running part (trapezoid over telemetry), with the
  // H2 weights SET_GAINS carries (and options.g212), whichever controller ran; absent without
  // SET_GAINS or running telemetry.
  std::optional<double> h2_cost;
  std::string controller;  // "h2", "kanayama_pi", "h2i" or "" when no SET_GAINS
  double lookahead_m = 0;
  // Link.
  rl_decoder_stats rx_decoder{};  // robot -> ground framing counters
  std::uint64_t rx_unpack_errors = 0;
  std::uint64_t rx_seq_gaps = 0;  // frames lost robot -> ground
  std::uint64_t rx_bytes = 0, tx_bytes = 0, rx_frames = 0, tx_frames = 0;
  std::uint64_t retransmitted_samples = 0;  // samples sent more than once
  // The most bytes sent / received in any 1 s window of host time (record times in (t - 1 s,
  // t]): each direction's worst use of the line, against its byte rate (baud / 10 for 8N1).
  std::uint64_t tx_peak_1s_bytes = 0, rx_peak_1s_bytes = 0;
  std::vector<double> rtt_ms;
  double rtt_p50_ms = 0, rtt_p95_ms = 0, rtt_max_ms = 0;
  // Robot.
  std::uint64_t watchdog_stops = 0, underruns = 0, estops = 0, resets = 0;
  std::uint64_t events = 0;
  double saturated_pct = 0;  // % of RUNNING telemetry with RL_TF_SATURATED
  double peak_volts = 0;     // max |motor command| while RUNNING [V]
  bool traj_done = false;    // the robot reported the end of the reference
  bool stopped = false;      // the last telemetry says STOPPED

  nlohmann::json to_json() const;
};

class RunAnalyzer {
 public:
  explicit RunAnalyzer(AnalyzerOptions options = {});

  // Bytes the ground sent / received at host time t_us, in order.
  void tx(std::int64_t t_us, std::span<const std::uint8_t> bytes);
  void rx(std::int64_t t_us, std::span<const std::uint8_t> bytes);

  const std::vector<TelemetryPoint>& points() const { return points_; }
  // Moves the points out (the analyzer keeps none after this).
  std::vector<TelemetryPoint> take_points() { return std::move(points_); }
  // The run's events so far (see RunEvent; empty unless options.keep_points).
  const std::vector<RunEvent>& events() const { return events_; }
  RunSummary summary() const;
  // The reference samples of the last segment (index k at k * period).
  const std::vector<std::optional<wire::Setpoint>>& samples() const { return samples_; }
  std::uint16_t period_ms() const { return period_ms_; }
  const std::optional<wire::SetParams>& params() const { return params_; }
  const std::optional<wire::SetGains>& gains() const { return gains_; }
  // Live figures for a status display, cheap at any time: the recomputed error of every
  // telemetry with a reference so far (no settling window) and of the last one [m].
  const RunningStats& error_so_far() const { return err_all_; }
  double last_error_m() const { return err_last_m_; }
  LiveLink live_link() const;
  // Every point and event from now on also goes to `observer` (nullptr: none). Not owned.
  void set_observer(RunObserver* observer) { observer_ = observer; }

 private:
  void on_tx_frame(const wire::Frame& f, double t_s);
  void on_rx_frame(const wire::Frame& f, double t_s);
  std::optional<double> cost() const;

  // Bytes of the last second of one direction, for its worst 1 s window.
  struct WindowPeak {
    std::deque<std::pair<std::int64_t, std::size_t>> recent;  // (t_us, bytes), last second
    std::uint64_t sum = 0;                                    // their bytes
    std::uint64_t peak = 0;                                   // the largest sum so far
    void add(std::int64_t t_us, std::size_t bytes);
  };

  AnalyzerOptions opt_;
  wire::Decoder tx_dec_, rx_dec_;
  std::optional<std::int64_t> t0_us_;
  double t_last_s_ = 0;
  std::vector<TelemetryPoint> points_;
  std::vector<RunEvent> events_;
  std::vector<std::optional<wire::Setpoint>> samples_;
  std::uint16_t period_ms_ = 0;
  bool started_ = false;
  std::optional<wire::SetParams> params_;
  std::optional<wire::SetGains> gains_;
  std::optional<std::uint16_t> last_rx_seq_;
  std::uint32_t hello_acks_ = 0;
  std::vector<std::pair<std::uint32_t, double>> pings_;  // id, host time sent [s]
  RunSummary s_;
  std::vector<TrackSample> track_;  // estimated C against the reference while RUNNING
  RunningStats err_robot_;          // |error| as the robot reports it, after settling
  RunningStats err_all_;            // recomputed |error|, whole run (live display)
  double err_last_m_ = 0;           // ... the last one
  std::uint64_t running_ = 0, saturated_ = 0;
  std::uint64_t distinct_samples_ = 0;
  WindowPeak tx_window_, rx_window_;
  unsigned buffer_capacity_ = 0, buffer_fill_ = 0;
  RunObserver* observer_ = nullptr;
  void add_event(RunEvent e);
};

// The TRUTH records of an emulator truth log (runlog::TruthValues), summarised: what a truth
// log holds instead of link traffic.
struct TruthSummary {
  std::uint64_t malformed = 0;  // CRC-valid TRUTH records not of 80 bytes, or non-finite values
  std::optional<double> first_t_s, last_t_s;  // emulator time of the first and last record [s]
  RunningStats err;  // |C_true - reference| [m] over the records with an active reference
};

// A whole run log read back (what `ground replay` reports): the records of the file in order,
// TX and RX bytes fed to one RunAnalyzer exactly as `ground tx` fed its own analyzer during the
// run, so the summary is the same, number for number. Corrupt records are skipped and counted
// and a torn tail is never decoded (runlog::Parser); what remains is summarised.
struct LogAnalysis {
  nlohmann::json header;  // the log's header JSON
  std::uint16_t format_version = 0;
  runlog::ParseStats parse;  // torn tail, corrupt records, skipped bytes
  std::uint64_t tx_records = 0, rx_records = 0, note_records = 0, truth_records = 0;
  TruthSummary truth;  // the TRUTH records (an emulator truth log)
  RunSummary summary;
  std::vector<TelemetryPoint> points;  // every telemetry frame (when options.keep_points)
  std::vector<RunEvent> events;        // timed events (when options.keep_points)
  // Session notes in order: {"level", "text", "t_s"} (t_s: host time since the first TX/RX
  // record [s]). The summary NOTE is not among them.
  std::vector<nlohmann::json> notes;
  std::optional<nlohmann::json> recorded_summary;  // the {"summary": ...} NOTE of the run
  // The reference of the last segment, as RunAnalyzer::samples() and period_ms().
  std::vector<std::optional<wire::Setpoint>> samples;
  std::uint16_t period_ms = 0;
};

// The analysis options a run used, from its log header, as `ground tx` sets them: settle_s
// from "session"."settle_s" (2 s when absent), G_212 from "gains"."h2"."G212" (zero when absent
// or not a 2x2 array of numbers). keep_points is true.
AnalyzerOptions analyzer_options_for(const nlohmann::json& header);

// Parses and analyses a run log held in memory; `name` names it in errors.
// @throws ConfigError as runlog::Parser (not a log, newer format version, corrupt header).
LogAnalysis analyze_log(std::span<const std::uint8_t> data, const std::string& name,
                        const AnalyzerOptions& options);
// The same over a parser whose header was read (e.g. one streaming a file: bounded memory
// unless options.keep_points). A NOTE {"summary": x} whose x is not an object is an error.
// @throws ConfigError naming `name` and the record's byte offset.
LogAnalysis analyze_log(runlog::Parser& parser, const std::string& name,
                        const AnalyzerOptions& options);

}  // namespace ground
