// Reading a run log in the integration tests with the project's own reader (runlog::Parser)
// and analyser (RunAnalyzer, the code that produces the numbers `ground tx` prints).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "ground/analysis.hpp"
#include "ground/runlog.hpp"
#include "ground/wire.hpp"

namespace ground::itest {

struct TimedFrame {
  std::uint64_t t_us = 0;  // time of the record that completed the frame [µs]
  wire::Frame frame;
};

struct LogContents {
  nlohmann::json header;
  runlog::ParseStats stats;
  std::vector<nlohmann::json> notes;  // every NOTE record's JSON, in order
  std::vector<TimedFrame> tx, rx;     // frames decoded from TX and RX records
  rl_decoder_stats rx_decoder{};      // framing counters of the RX stream
  std::uint64_t rx_unpack_errors = 0;
  std::uint64_t tx_records = 0, rx_records = 0, truth_records = 0;
  std::uint64_t last_t_us = 0;         // time of the last record
  RunSummary summary;                  // RunAnalyzer over the TX and RX records
  std::vector<TelemetryPoint> points;  // its telemetry points

  // The NOTE {"summary": ...} written at the end of a run, or null.
  const nlohmann::json* final_summary() const;
  // True when some NOTE's text contains s.
  bool has_note(const std::string& s) const;
  // Frames of a given type sent / received.
  std::size_t tx_count(std::uint8_t type) const;
  std::size_t rx_count(std::uint8_t type) const;
};

// Parses the file. Throws (ConfigError) when it is not a readable run log.
LogContents read_log(const std::string& path, AnalyzerOptions options = {});
LogContents parse_log(const std::vector<std::uint8_t>& bytes, const std::string& name,
                      AnalyzerOptions options = {});

}  // namespace ground::itest
