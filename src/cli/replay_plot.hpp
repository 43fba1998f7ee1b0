// `ground replay --plot FILE.svg`: one SVG document with a header (what the run was and its key
// numbers), the path of the controlled point against the reference on equal axis scales with
// the start and the end marked, axes in metres (the paper's figures 5 and 6), and the tracking
// error over time with the settling time and the RMS after it. With two logs (--compare) both
// runs are overlaid in each panel. Written with the project's SVG writer (ground/svg.hpp).
#pragma once

#include <string>
#include <vector>

#include "replay_report.hpp"

namespace ground::cli::replay {

// logs: one or two (A and B); labels name them in the legends ("A", "B"; ignored for one).
std::string render_figure(const std::vector<const LoadedLog*>& logs);

}  // namespace ground::cli::replay
