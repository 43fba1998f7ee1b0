// Diagnostics: every message `ground` writes for a person about what it is doing or what went
// wrong (information, warnings, errors, debug detail) goes through here, and through spdlog
// behind it. Not diagnostics, and so not here: a command's result (stdout), the live status
// line and the end-of-run summary.
//
// One format on stderr:
//   ground: TEXT                          information, no run time
//   ground: [  1.234 s] TEXT              information at run time 1.234 s
//   ground: warning: TEXT                 (error:, debug:, trace: likewise)
//   ground: [  1.234 s] warning: TEXT
// The run time is the run's own clock (the session's, virtual under --emulate), not the wall
// clock. The level word is coloured (warning yellow, error red) only when stderr is a
// terminal and NO_COLOR is unset or empty (https://no-color.org).
//
// Optionally also as JSON lines in a file (--diag-log FILE), one object a message, every
// level the stderr threshold lets through:
//   {"time":"2026-12-17T10:11:12.345Z","t_s":1.234,"level":"warning","msg":"TEXT"}
// time: the wall clock (UTC, milliseconds); t_s: the run time, null outside a run.
//
// Before configure() the messages go to stderr at level info, so that a command-line error
// met while parsing is still reported in the same format.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <utility>

#include <fmt/format.h>

namespace ground::diag {

enum class Level { kTrace, kDebug, kInfo, kWarn, kError, kOff };

// "trace", "debug", "info", "warn", "error", "off" (the --log-level words).
const char* level_name(Level level);
// The inverse of level_name; nullopt for any other text.
std::optional<Level> parse_level(std::string_view text);

struct Settings {
  Level level = Level::kInfo;
  std::string json_path;  // --diag-log FILE ("" = none): appended to, created if absent
};

// (Re)configures the process's diagnostics. @throws ground::ConfigError when json_path cannot
// be opened for appending ("--diag-log FILE: cannot open: REASON").
void configure(const Settings& settings);

// Whether a message at `level` is written anywhere (e.g. kInfo is off under -q).
bool enabled(Level level);

// One message (no trailing newline), outside a run or at run time t_s [s].
void log(Level level, std::string_view text);
void log_at(Level level, double t_s, std::string_view text);

// Buffered output is written out (before the process exits, or a child is started).
void flush();

template <class... A>
void trace(fmt::format_string<A...> f, A&&... a) {
  if (enabled(Level::kTrace)) log(Level::kTrace, fmt::format(f, std::forward<A>(a)...));
}
template <class... A>
void debug(fmt::format_string<A...> f, A&&... a) {
  if (enabled(Level::kDebug)) log(Level::kDebug, fmt::format(f, std::forward<A>(a)...));
}
template <class... A>
void info(fmt::format_string<A...> f, A&&... a) {
  if (enabled(Level::kInfo)) log(Level::kInfo, fmt::format(f, std::forward<A>(a)...));
}
template <class... A>
void warn(fmt::format_string<A...> f, A&&... a) {
  if (enabled(Level::kWarn)) log(Level::kWarn, fmt::format(f, std::forward<A>(a)...));
}
template <class... A>
void error(fmt::format_string<A...> f, A&&... a) {
  if (enabled(Level::kError)) log(Level::kError, fmt::format(f, std::forward<A>(a)...));
}

}  // namespace ground::diag
