// A run as MCAP (for Foxglove, PlotJuggler, the mcap CLI): the run log's records in, JSON
// channels out. `ground tx --mcap` feeds it the records as it logs them, `ground replay
// --mcap` the records of a log file: the same records give the same file.
//
// Channels (message encoding "json", schema encoding "jsonschema"; README "MCAP export"):
//   /robot/pose        foxglove.PoseInFrame  estimated axle midpoint A and heading, frame "world"
//   /reference/pose    foxglove.PoseInFrame  p_r at each telemetry time, heading of pdot_r
//   /reference/path    foxglove.PosesInFrame every streamed sample of a segment, at its START
//   /tf                foxglove.FrameTransform world -> robot, from the pose estimate
//   /telemetry         ground.Telemetry      every TELEMETRY frame, SI units, state and flags named
//   /reference         ground.Reference      the reference at each telemetry time, the error
//   /setpoints         ground.Setpoints      every SETPOINTS frame sent
//   /events            ground.Event          every EVENT frame, its code named
//   /notes             foxglove.Log          ground's session notes
//   /link              ground.LinkStats      link counters once a second and at the end
//   /frames/tx, /frames/rx  ground.Frame     every decoded frame, type, seq and its description
//   /raw/tx, /raw/rx   ground.RawBytes       each logged chunk of bytes, base64
// Metadata: "run_header" (the log header's top-level keys; strings as they are, the rest as
// JSON) and, when the run log has its summary NOTE, "run_summary" (the same for the summary).
// Times: log_time = wall_clock_start + (t_us - monotonic_start_us), in ns since 1970 (the
// record time alone when the header lacks them).
#pragma once

#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "ground/analysis.hpp"
#include "ground/mcap.hpp"
#include "ground/runlog.hpp"
#include "ground/wire.hpp"

namespace ground {

class McapRunExporter {
 public:
  // Writes the MCAP header, the schemas, the channels and the "run_header" metadata at once.
  // compression: the chunks' (default none).
  McapRunExporter(mcap::Writer::Sink sink, const nlohmann::json& header, const std::string& library,
                  mcap::Compression compression = {});
  McapRunExporter(const McapRunExporter&) = delete;
  McapRunExporter& operator=(const McapRunExporter&) = delete;

  // One run-log record (TX, RX, NOTE; TRUTH records are not exported).
  void record(runlog::RecordKind kind, std::uint64_t t_us, std::span<const std::uint8_t> payload);
  // The reference paths, the last link statistics, "run_summary", the summary section.
  void finish();

  // Messages written on a topic so far (0 for an unknown topic).
  std::uint64_t count(const std::string& topic) const;
  const mcap::Writer& writer() const { return w_; }

  // The topics, in channel id order.
  static const std::vector<std::string>& topics();

 private:
  std::uint64_t log_ns(std::uint64_t t_us) const;
  void write(const std::string& topic, std::uint64_t t_us, const nlohmann::json& msg);
  void on_tx_frame(const wire::Frame& f, std::uint64_t t_us);
  void on_rx_frame(const wire::Frame& f, std::uint64_t t_us);
  void link_stats(std::uint64_t t_us);
  void path_message(std::uint64_t start_t_us);

  mcap::Writer w_;
  std::map<std::string, std::uint16_t> channel_;
  std::optional<std::int64_t> wall_ns_minus_mono_;  // wall_clock_start - monotonic_start_us
  std::optional<std::uint64_t> t0_us_;              // the first TX/RX record
  RunAnalyzer analyzer_;
  wire::Decoder tx_dec_, rx_dec_;
  std::uint64_t tx_bytes_ = 0, rx_bytes_ = 0, tx_frames_ = 0, rx_frames_ = 0;
  std::uint64_t rx_seq_gaps_ = 0, pings_ = 0, pongs_ = 0;
  std::optional<std::uint16_t> last_rx_seq_;
  std::deque<std::uint16_t> telemetry_seqs_;  // of TELEMETRY frames not yet exported
  std::map<std::uint32_t, std::uint64_t> ping_sent_us_;
  std::optional<double> last_rtt_ms_;
  std::uint64_t next_link_us_ = 0, last_t_us_ = 0;
  // The reference of the segment being streamed: samples by index, the START's time.
  std::map<std::uint32_t, wire::Setpoint> samples_;
  std::uint16_t period_ms_ = 0;
  std::optional<std::uint64_t> segment_start_us_;
  std::optional<nlohmann::json> summary_;
  bool finished_ = false;
};

// RFC 4648 base64 of bytes (the JSON schemas' "contentEncoding": "base64").
std::string base64(std::span<const std::uint8_t> bytes);

}  // namespace ground
