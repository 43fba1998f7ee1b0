// Human-readable run reports shared by `ground tx` and `ground replay`.
#pragma once

#include <string>
#include <vector>

#include "ground/analysis.hpp"
#include "ground/session.hpp"

namespace ground::cli {

// Label/value rows, printed as an aligned two-column table.
struct Report {
  std::string title;
  std::vector<std::pair<std::string, std::string>> rows;
  void add(std::string label, std::string value) {
    rows.emplace_back(std::move(label), std::move(value));
  }
  std::string str() const;
};

// Rows for everything a RunSummary holds (tracking, cost, link, robot).
void add_summary_rows(Report& r, const RunSummary& s, double settle_s);

// One status line for the live display: progress and buffer from the session, the tracking
// error now and its RMS so far from the run's analyzer, RTT, CRC errors and lost frames.
std::string status_line(const Session& s, const RunAnalyzer& a);

// "1.23 mm", "45.6 mm", "1.234 m" for a length in metres.
std::string format_length(double m);

}  // namespace ground::cli
