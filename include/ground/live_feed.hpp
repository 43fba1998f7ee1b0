// The live view's model (`ground tx|replay --view`, README "Live view"): what the browser page
// is shown, kept from the run analyzer's points and events (a RunObserver), the session's phase
// and notes and the link figures, and handed out as JSON updates, one client at a time, each
// from where that client last was (its Cursor). Pure: no socket, no clock. The web server
// (ground/io/view_server.hpp) decides when a client gets its next update (at most every
// kMinUpdateInterval) and sends it; everything that came in between is in that one update, so a
// slow client gets fewer, larger updates and the run never waits for it.
//
// Update messages (text, one JSON object each):
//   {"type":"update","full":true|false,"info":{...}         (full only: set_info's object)
//    "reference":[[x,y],...]                                 (when new to the client) [m]
//    "points":[[t,cx,cy,rx,ry,err,v,omega,vl,vr],...]        (since the client's last update;
//                                                             rx, ry, err null without a reference)
//    "events":[{"t","kind","text"},...], "now":{...}|null, "link":{...}, "phase":"...",
//    "outcome":{...}|null, "playback":{...}|null}
// t: host time since the run's first byte [s]; cx, cy: the estimated controlled point C,
// rx, ry the reference p_r at that telemetry, err |C - p_r| [m], v [m/s], omega [rad/s], vl, vr
// the motor commands [V]. "full" tells the page to drop
// what it has (first update, and after reset(): a replay's seek).
//
// Commands from the page (text, one JSON object): {"cmd":"stop"|"estop"|"play"|"pause"|
// "seek"|"speed","token":"...","t":s (seek),"x":factor (speed)}.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "ground/analysis.hpp"

namespace ground {

// [µs] at most one update a client this often: 25 a second.
inline constexpr std::int64_t kMinUpdateInterval_us = 40'000;

class LiveFeed : public RunObserver {
 public:
  struct Options {
    double min_point_interval_s = 0.02;  // [s] points closer in time than this are not kept
    std::size_t max_points = 200'000;    // then every other point is dropped
    std::size_t max_events = 2'000;      // older events are dropped
    // The session's notes (tx, replay) tell each robot EVENT with its argument and the robot's
    // time: the analyzer's shorter "robot_event" for the same EVENT is then not listed too.
    bool robot_events_in_notes = false;
  };
  explicit LiveFeed(Options options);
  LiveFeed() : LiveFeed(Options{}) {}

  // Static facts about the run for the page (mode "tx" or "replay", title, settle_s, ...).
  void set_info(nlohmann::json info);
  // The planned reference path [m], drawn under the run.
  void set_reference(std::vector<std::array<double, 2>> path);
  void on_point(const TelemetryPoint& p) override;
  void on_event(const RunEvent& e) override;
  // A session note at host time t_s [s]; level "info", "warn" or "error".
  void note(double t_s, std::string_view level, std::string_view text);
  void set_phase(std::string_view phase);
  void set_link(const LiveLink& link);
  // The run ended: outcome name, its text, the exit code.
  void set_outcome(std::string_view outcome, std::string_view text, int exit_code);
  // Replay: {"t", "duration", "speed", "playing"}.
  void set_playback(nlohmann::json playback);
  // Everything but info starts over (a replay's seek); every client gets a full update next.
  void reset();

  struct Cursor {
    std::uint64_t generation = ~std::uint64_t{0};  // never seen
    std::uint64_t version = 0;                     // the feed's version at its last update
    std::uint64_t reference_version = 0;
    std::size_t points = 0;    // points it has (index into the feed's)
    std::uint64_t events = 0;  // events it has (count ever added)
  };
  // The update that brings a client at `cursor` up to date, or "" when it is; advances it.
  std::string update(Cursor& cursor);

  std::size_t point_count() const { return points_.size(); }
  std::uint64_t version() const { return version_; }

 private:
  struct Point {
    double t, cx, cy, rx, ry, err, v, omega, vl, vr;
    bool has_ref;
  };
  struct Event {
    double t;
    std::string kind, text;
  };
  void changed() { ++version_; }

  Options opt_;
  nlohmann::json info_ = nlohmann::json::object();
  std::vector<std::array<double, 2>> reference_;
  std::uint64_t reference_version_ = 0;
  std::vector<Point> points_;
  std::uint64_t generation_ = 0;  // bumps on reset() and when points are thinned
  std::vector<Event> events_;
  std::uint64_t events_added_ = 0;  // ever, this generation
  nlohmann::json now_;              // the last telemetry's figures (null before one)
  nlohmann::json link_ = nlohmann::json::object();
  std::string phase_;
  nlohmann::json outcome_;
  nlohmann::json playback_;
  std::uint64_t version_ = 1;
};

// What the page may ask.
struct ViewCommand {
  enum class Kind { kStop, kEstop, kPlay, kPause, kSeek, kSpeed } kind;
  double value = 0;  // seek: the time [s]; speed: the factor
};
// Replay speeds the page offers and a command may ask: 0.25x to 8x.
inline constexpr double kMinReplaySpeed = 0.25, kMaxReplaySpeed = 8.0;

// A command message from the page, checked: valid JSON object, the run's token, a known "cmd",
// seek with a finite "t" >= 0, speed with "x" in [0.25, 8]. nullopt with `why` set otherwise
// ("bad token", "unknown command \"x\"", ...).
std::optional<ViewCommand> parse_view_command(std::string_view text, std::string_view token,
                                              std::string& why);

// Compares a presented token with the run's in time independent of where they differ.
bool token_equal(std::string_view presented, std::string_view token);
// The value of `key` in a request target's query ("/ws?token=abc" -> "abc"); nullopt if absent.
std::optional<std::string> query_value(std::string_view target, std::string_view key);

// Who may talk to the view: a request's method, target, Host and Origin ("" when absent)
// against the run's token and the host:port names it is served as.
struct ViewRequest {
  std::string_view method, target, host, origin;
  bool websocket_upgrade = false;
};
enum class ViewRoute { kPage, kSocket, kForbidden, kNotFound, kBadMethod };
// Forbidden (403): a Host that is not one of `hosts` (a DNS-rebinding page), an Origin present
// and not "http://" + one of `hosts` (another site's page), no token or a wrong one. Then
// GET / (or /index.html) is the page, GET /ws with an upgrade the socket; other paths are
// NotFound, other methods BadMethod.
ViewRoute route_view_request(const ViewRequest& r, std::string_view token,
                             const std::vector<std::string>& hosts);

}  // namespace ground
