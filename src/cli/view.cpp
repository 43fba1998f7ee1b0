#include "view.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <vector>

#include <fmt/core.h>

#include "command.hpp"
#include "ground/analysis.hpp"
#include "ground/diag.hpp"
#include "ground/jsonconf.hpp"
#include "ground/runlog.hpp"
#include "options.hpp"
#include "replay_report.hpp"

namespace ground::cli {

void add_view_options(CLI::App& app, ViewArgs& args) {
  CLI::App& view = section(app, "Live view");
  args.option = complete_with(
      view.add_option("--view", args.port_text,
                      "Serve a live view of the run in a browser on this port of "
                      "127.0.0.1 (0 or no value: the kernel chooses); the URL, with "
                      "the run's token, is printed at the start (README \"Live view\")")
          ->expected(0, 1)
          ->type_name("[PORT]"),
      {.words = {"0"}});
  complete_with(view.add_option("--view-bind", args.bind,
                                "The address the live view listens on: another interface only "
                                "when given (default 127.0.0.1)")
                    ->type_name("ADDR")
                    ->needs(args.option),
                {.words = {"127.0.0.1", "::1"}});
}

io::ViewOptions view_options(const ViewArgs& args) {
  io::ViewOptions o;
  o.bind = args.bind;
  if (!args.port_text.empty()) {
    const std::optional<double> v = jsonconf::parse_decimal(args.port_text);
    if (!v || *v < 0 || *v > 65535 || *v != static_cast<double>(static_cast<unsigned>(*v)))
      throw Exit(kExitUsage,
                 fmt::format("--view {}: not a port (an integer in [0, 65535])", args.port_text));
    o.port = static_cast<std::uint16_t>(*v);
  }
  return o;
}

LiveView::LiveView(io::asio::io_context& io, const ViewArgs& args, nlohmann::json info)
    // ground emu's view has no session, so no notes: there the analyzer's entry is the one.
    : feed_(LiveFeed::Options{.robot_events_in_notes = info.value("mode", "") != "emu"}) {
  const io::ViewOptions opt = view_options(args);
  feed_.set_info(std::move(info));
  std::error_code ec;
  std::string why;
  server_ = io::ViewServer::open(io, feed_, view_page(), opt, ec, why);
  if (!server_) throw Exit(ec == std::errc::invalid_argument ? kExitUsage : kExitLink, why);
  server_->on_warning = [](const std::string& w) { diag::warn("{}", w); };
  url_ = server_->url();
  // The address (with its token) is what --view was asked for: said even under -q, in the
  // messages' format, as the status line is written without them.
  if (diag::enabled(diag::Level::kInfo)) {
    diag::info("live view: {}", url_);
  } else {
    std::fprintf(stderr, "ground: live view: %s\n", url_.c_str());
    std::fflush(stderr);
  }
  server_->start();
}

namespace {

struct StoredRecord {
  runlog::RecordKind kind;
  std::int64_t t_us;
  std::vector<std::uint8_t> payload;
};

// The log played into a feed at a chosen speed: records up to the play position go to a
// RunAnalyzer observed by the feed, as `ground tx` fed its own during the run. A seek backwards
// starts the analysis over and feeds the records up to the new position at once.
class ReplayPlayer {
 public:
  ReplayPlayer(std::vector<StoredRecord> records, AnalyzerOptions options, LiveFeed& feed)
      : records_(std::move(records)), options_(options), feed_(feed) {
    options_.keep_points = false;
    for (const StoredRecord& r : records_) {
      if (r.kind == runlog::RecordKind::kNote) continue;
      if (!t0_us_) t0_us_ = r.t_us;
      duration_s_ = static_cast<double>(r.t_us - *t0_us_) / 1e6;
    }
    seek(0);
    playing_ = true;
    publish();  // a client that connects before the first tick gets the playback state too
  }

  double duration() const { return duration_s_; }

  void command(const ViewCommand& c) {
    switch (c.kind) {
      case ViewCommand::Kind::kPlay:
        if (t_s_ >= duration_s_) seek(0);
        playing_ = true;
        break;
      case ViewCommand::Kind::kPause:
        playing_ = false;
        break;
      case ViewCommand::Kind::kSeek:
        seek(std::min(c.value, duration_s_));
        break;
      case ViewCommand::Kind::kSpeed:
        speed_ = c.value;
        break;
      case ViewCommand::Kind::kStop:
      case ViewCommand::Kind::kEstop:
        break;  // nothing runs: the page shows no such buttons in a replay
    }
    publish();
  }

  // Called every update tick: plays on by the wall time since the last call times the speed.
  void tick() {
    const auto now = std::chrono::steady_clock::now();
    const double dt = std::chrono::duration<double>(now - last_tick_).count();
    last_tick_ = now;
    if (playing_) {
      t_s_ = std::min(duration_s_, t_s_ + dt * speed_);
      feed_to(t_s_);
      if (t_s_ >= duration_s_) playing_ = false;
    }
    publish();
  }

 private:
  void seek(double t) {
    feed_.reset();
    analyzer_ = std::make_unique<RunAnalyzer>(options_);
    analyzer_->set_observer(&feed_);
    next_ = 0;
    t_s_ = t;
    feed_to(t);
  }

  void feed_to(double t) {
    if (!t0_us_) return;
    const std::int64_t until = *t0_us_ + static_cast<std::int64_t>(t * 1e6);
    for (; next_ < records_.size() && records_[next_].t_us <= until; ++next_) {
      const StoredRecord& r = records_[next_];
      const double rt = static_cast<double>(r.t_us - *t0_us_) / 1e6;
      switch (r.kind) {
        case runlog::RecordKind::kTx:
          analyzer_->tx(r.t_us, r.payload);
          break;
        case runlog::RecordKind::kRx:
          analyzer_->rx(r.t_us, r.payload);
          break;
        case runlog::RecordKind::kNote: {
          const std::string text(r.payload.begin(), r.payload.end());
          const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
          if (!j.is_object()) break;
          if (const auto s = j.find("summary"); s != j.end() && s->is_object()) {
            feed_.set_outcome(s->value("outcome", std::string("?")),
                              s->value("outcome_text", std::string()), s->value("exit_code", -1));
          } else if (j.contains("text")) {
            feed_.note(rt, j.value("level", std::string("info")), j.value("text", std::string()));
          }
          break;
        }
        default:
          break;
      }
    }
    feed_.set_link(analyzer_->live_link());
  }

  void publish() {
    feed_.set_phase(playing_ ? "playing" : t_s_ >= duration_s_ ? "end" : "paused");
    feed_.set_playback({{"t", std::round(t_s_ * 1e3) / 1e3},
                        {"duration", std::round(duration_s_ * 1e3) / 1e3},
                        {"speed", speed_},
                        {"playing", playing_}});
  }

  std::vector<StoredRecord> records_;
  AnalyzerOptions options_;
  LiveFeed& feed_;
  std::unique_ptr<RunAnalyzer> analyzer_;
  std::optional<std::int64_t> t0_us_;
  double duration_s_ = 0;
  std::size_t next_ = 0;
  double t_s_ = 0;
  double speed_ = 1;
  bool playing_ = false;
  std::chrono::steady_clock::time_point last_tick_ = std::chrono::steady_clock::now();
};

}  // namespace

void run_replay_view(const std::string& log_path, std::optional<double> settle_s,
                     const ViewArgs& args) {
  const replay::LoadedLog log = replay::load_log(log_path, settle_s, false);
  std::unique_ptr<runlog::Parser> parser =
      log_path == "-" ? std::make_unique<runlog::Parser>(log.stdin_bytes, "stdin")
                      : std::make_unique<runlog::Parser>(log_path);
  std::vector<StoredRecord> records;
  while (const std::optional<runlog::Record> r = parser->next()) {
    if (r->kind != runlog::RecordKind::kTx && r->kind != runlog::RecordKind::kRx &&
        r->kind != runlog::RecordKind::kNote)
      continue;
    records.push_back({r->kind, static_cast<std::int64_t>(r->t_us),
                       std::vector<std::uint8_t>(r->payload.begin(), r->payload.end())});
  }

  io::asio::io_context io;
  LiveView view(io, args,
                {{"mode", "replay"},
                 {"title", fmt::format("replay of {}: {}", log_path, replay::run_title(log))},
                 {"settle_s", log.options.settle_s}});
  std::vector<std::array<double, 2>> ref;
  for (const auto& s : log.analysis.samples)
    if (s) ref.push_back({s->x, s->y});
  view.feed().set_reference(std::move(ref));
  ReplayPlayer player(std::move(records), log.options, view.feed());
  view.server().before_update = [&] { player.tick(); };
  view.server().on_command = [&](const ViewCommand& c) { player.command(c); };
  diag::info("replaying {} ({:.1f} s) in the live view; Ctrl-C ends", log_path, player.duration());

  io::asio::signal_set signals(io, SIGINT, SIGTERM);
  signals.async_wait([&](const boost::system::error_code& ec, int) {
    if (!ec) view.server().finish();
  });
  io.run();
}

}  // namespace ground::cli
