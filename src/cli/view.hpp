// --view[=PORT] and --view-bind ADDR (README "Live view"): the live view of a run in a browser,
// for `ground tx`, `ground replay LOG` (a player: play, pause, scrub, speed) and the re-streamed
// run of `ground replay --to|--emulate`. The page (view.html, compiled in), the feed
// (ground/live_feed.hpp) and its web server (ground/io/view_server.hpp) on the run's io_context.
#pragma once

#include <CLI/CLI.hpp>

#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "ground/io/asio.hpp"
#include "ground/io/view_server.hpp"
#include "ground/live_feed.hpp"

namespace ground::cli {

// The page, compiled in from view.html (view_page.cpp, generated).
std::string_view view_page();

struct ViewArgs {
  std::string port_text;  // --view's value ("" = bare --view: 0)
  std::string bind = "127.0.0.1";
  CLI::Option* option = nullptr;  // --view, to know whether it was given
  bool given() const { return option != nullptr && option->count() > 0; }
};
// Adds --view[=PORT] and --view-bind ADDR in a "Live view" section.
void add_view_options(CLI::App& app, ViewArgs& args);
// The server's settings. @throws Exit (usage) for a port that is not in [0, 65535].
io::ViewOptions view_options(const ViewArgs& args);

// A live view being served: the feed and its server, the URL said once (diag, info).
class LiveView {
 public:
  // @throws Exit: usage (a bad --view-bind address), link (the port cannot be listened on).
  LiveView(io::asio::io_context& io, const ViewArgs& args, nlohmann::json info);
  LiveFeed& feed() { return feed_; }
  io::ViewServer& server() { return *server_; }
  const std::string& url() const { return url_; }

 private:
  LiveFeed feed_;
  std::unique_ptr<io::ViewServer> server_;
  std::string url_;
};

// ground replay LOG --view: serves the log as a player until Ctrl-C (exit 0).
// @throws ConfigError as load_log (not a log, ...).
void run_replay_view(const std::string& log_path, std::optional<double> settle_s,
                     const ViewArgs& args);

}  // namespace ground::cli
