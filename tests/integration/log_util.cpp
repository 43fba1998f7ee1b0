#include "log_util.hpp"

#include <algorithm>

namespace ground::itest {

const nlohmann::json* LogContents::final_summary() const {
  for (const auto& n : notes) {
    if (n.contains("summary")) return &n.at("summary");
  }
  return nullptr;
}

bool LogContents::has_note(const std::string& s) const {
  return std::any_of(notes.begin(), notes.end(), [&](const nlohmann::json& n) {
    return n.contains("text") && n.at("text").is_string() &&
           n.at("text").get<std::string>().find(s) != std::string::npos;
  });
}

std::size_t LogContents::tx_count(std::uint8_t type) const {
  return static_cast<std::size_t>(std::count_if(
      tx.begin(), tx.end(), [&](const TimedFrame& f) { return f.frame.type == type; }));
}

std::size_t LogContents::rx_count(std::uint8_t type) const {
  return static_cast<std::size_t>(std::count_if(
      rx.begin(), rx.end(), [&](const TimedFrame& f) { return f.frame.type == type; }));
}

LogContents parse_log(const std::vector<std::uint8_t>& bytes, const std::string& name,
                      AnalyzerOptions options) {
  LogContents c;
  runlog::Parser parser(bytes, name);
  c.header = parser.header();
  RunAnalyzer analyzer(options);
  wire::Decoder txd, rxd;
  while (const auto rec = parser.next()) {
    c.last_t_us = std::max(c.last_t_us, rec->t_us);
    switch (rec->kind) {
      case runlog::RecordKind::kTx:
        ++c.tx_records;
        analyzer.tx(static_cast<std::int64_t>(rec->t_us), rec->payload);
        txd.feed(rec->payload, [&](const wire::Frame& f) { c.tx.push_back({rec->t_us, f}); });
        break;
      case runlog::RecordKind::kRx:
        ++c.rx_records;
        analyzer.rx(static_cast<std::int64_t>(rec->t_us), rec->payload);
        rxd.feed(rec->payload, [&](const wire::Frame& f) { c.rx.push_back({rec->t_us, f}); });
        break;
      case runlog::RecordKind::kNote:
        c.notes.push_back(nlohmann::json::parse(rec->payload.begin(), rec->payload.end()));
        break;
      case runlog::RecordKind::kTruth:
        ++c.truth_records;
        break;
    }
  }
  c.stats = parser.stats();
  c.rx_decoder = rxd.stats();
  c.rx_unpack_errors = rxd.unpack_errors();
  c.summary = analyzer.summary();
  c.points = analyzer.points();
  return c;
}

LogContents read_log(const std::string& path, AnalyzerOptions options) {
  return parse_log(runlog::read_file(path), path, options);
}

}  // namespace ground::itest
