// spdlog behind ground/diag.hpp: one logger, a coloured stderr sink and an optional JSON-lines
// file sink, each with its own formatter for the one format the header describes.
#include "ground/diag.hpp"

#include <chrono>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <memory>
#include <mutex>
#include <vector>

#include <spdlog/formatter.h>
#include <spdlog/logger.h>
#include <spdlog/sinks/ansicolor_sink.h>
#include <spdlog/sinks/basic_file_sink.h>
#include <nlohmann/json.hpp>

#include "ground/error.hpp"

namespace ground::diag {
namespace {

// The run time of the message being written: set by log_at around the logger call. The logger
// is synchronous, so the sinks format on the calling thread while it is set.
thread_local std::optional<double> t_current;

spdlog::level::level_enum to_spdlog(Level l) {
  switch (l) {
    case Level::kTrace:
      return spdlog::level::trace;
    case Level::kDebug:
      return spdlog::level::debug;
    case Level::kInfo:
      return spdlog::level::info;
    case Level::kWarn:
      return spdlog::level::warn;
    case Level::kError:
      return spdlog::level::err;
    case Level::kOff:
      return spdlog::level::off;
  }
  return spdlog::level::info;
}

// The word printed before the text on stderr: none for information.
std::string_view stderr_word(spdlog::level::level_enum l) {
  switch (l) {
    case spdlog::level::trace:
      return "trace";
    case spdlog::level::debug:
      return "debug";
    case spdlog::level::warn:
      return "warning";
    case spdlog::level::err:
    case spdlog::level::critical:
      return "error";
    default:
      return {};
  }
}

void append(spdlog::memory_buf_t& dest, std::string_view s) {
  dest.append(s.data(), s.data() + s.size());
}

// "ground: [  1.234 s] warning: TEXT\n", the level word as the sink's colour range.
class StderrFormatter final : public spdlog::formatter {
 public:
  void format(const spdlog::details::log_msg& msg, spdlog::memory_buf_t& dest) override {
    append(dest, "ground: ");
    if (t_current) fmt::format_to(std::back_inserter(dest), "[{:7.3f} s] ", *t_current);
    const std::string_view word = stderr_word(msg.level);
    if (!word.empty()) {
      msg.color_range_start = dest.size();
      append(dest, word);
      msg.color_range_end = dest.size();
      append(dest, ": ");
    }
    append(dest, std::string_view(msg.payload.data(), msg.payload.size()));
    append(dest, "\n");
  }
  std::unique_ptr<spdlog::formatter> clone() const override {
    return std::make_unique<StderrFormatter>();
  }
};

// {"time":"...Z","t_s":1.234,"level":"warning","msg":"TEXT"}
class JsonFormatter final : public spdlog::formatter {
 public:
  void format(const spdlog::details::log_msg& msg, spdlog::memory_buf_t& dest) override {
    const auto since = msg.time.time_since_epoch();
    const std::time_t secs =
        static_cast<std::time_t>(std::chrono::duration_cast<std::chrono::seconds>(since).count());
    const long ms = static_cast<long>(
        std::chrono::duration_cast<std::chrono::milliseconds>(since).count() % 1000);
    std::tm tm{};
    gmtime_r(&secs, &tm);
    char when[40];
    std::strftime(when, sizeof when, "%Y-%m-%dT%H:%M:%S", &tm);
    const std::string_view word = stderr_word(msg.level);
    const nlohmann::json line{{"time", fmt::format("{}.{:03d}Z", when, ms)},
                              {"t_s", t_current ? nlohmann::json(*t_current) : nlohmann::json()},
                              {"level", word.empty() ? std::string("info") : std::string(word)},
                              {"msg", std::string(msg.payload.data(), msg.payload.size())}};
    append(dest, line.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
    append(dest, "\n");
  }
  std::unique_ptr<spdlog::formatter> clone() const override {
    return std::make_unique<JsonFormatter>();
  }
};

bool no_color() {
  const char* v = std::getenv("NO_COLOR");
  return v != nullptr && v[0] != '\0';
}

struct State {
  std::mutex mutex;
  std::shared_ptr<spdlog::logger> logger;
  Level level = Level::kInfo;
};

State& state() {
  static State s;
  return s;
}

std::shared_ptr<spdlog::logger> make_logger(const Settings& settings) {
  using spdlog::color_mode;
  auto err = std::make_shared<spdlog::sinks::ansicolor_stderr_sink_mt>(
      no_color() ? color_mode::never : color_mode::automatic);
  err->set_formatter(std::make_unique<StderrFormatter>());
  std::vector<spdlog::sink_ptr> sinks{err};
  if (!settings.json_path.empty()) {
    // spdlog would make the missing directories: a typo must not make a tree.
    const std::filesystem::path parent = std::filesystem::path(settings.json_path).parent_path();
    std::error_code ec;
    if (!parent.empty() && !std::filesystem::is_directory(parent, ec)) {
      throw ConfigError(fmt::format("--diag-log {}: cannot open: no directory {}",
                                    settings.json_path, parent.string()));
    }
    std::shared_ptr<spdlog::sinks::basic_file_sink_mt> file;
    try {
      file = std::make_shared<spdlog::sinks::basic_file_sink_mt>(settings.json_path,
                                                                 /*truncate=*/false);
    } catch (const spdlog::spdlog_ex& e) {
      throw ConfigError(
          fmt::format("--diag-log {}: cannot open: {}", settings.json_path, e.what()));
    }
    file->set_formatter(std::make_unique<JsonFormatter>());
    sinks.push_back(file);
  }
  auto logger = std::make_shared<spdlog::logger>("ground", sinks.begin(), sinks.end());
  logger->set_level(to_spdlog(settings.level));
  logger->flush_on(spdlog::level::trace);  // in order with the status line and the summary
  return logger;
}

std::shared_ptr<spdlog::logger> logger() {
  State& s = state();
  std::lock_guard lock(s.mutex);
  if (!s.logger) s.logger = make_logger({});
  return s.logger;
}

}  // namespace

const char* level_name(Level level) {
  switch (level) {
    case Level::kTrace:
      return "trace";
    case Level::kDebug:
      return "debug";
    case Level::kInfo:
      return "info";
    case Level::kWarn:
      return "warn";
    case Level::kError:
      return "error";
    case Level::kOff:
      return "off";
  }
  return "?";
}

std::optional<Level> parse_level(std::string_view text) {
  for (Level l :
       {Level::kTrace, Level::kDebug, Level::kInfo, Level::kWarn, Level::kError, Level::kOff}) {
    if (text == level_name(l)) return l;
  }
  return std::nullopt;
}

void configure(const Settings& settings) {
  auto fresh = make_logger(settings);
  State& s = state();
  std::lock_guard lock(s.mutex);
  if (s.logger) s.logger->flush();
  s.logger = std::move(fresh);
  s.level = settings.level;
}

bool enabled(Level level) {
  State& s = state();
  std::lock_guard lock(s.mutex);
  return level != Level::kOff && level >= s.level;
}

void log(Level level, std::string_view text) {
  if (level == Level::kOff) return;
  logger()->log(to_spdlog(level), spdlog::string_view_t(text.data(), text.size()));
}

void log_at(Level level, double t_s, std::string_view text) {
  t_current = t_s;
  log(level, text);
  t_current.reset();
}

void flush() {
  logger()->flush();
}

}  // namespace ground::diag
