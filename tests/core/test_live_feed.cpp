// The live view's pure parts (ground/live_feed.hpp): updates coalesced per client from its
// cursor, the message JSON, the commands and the request checks (token, Host, Origin).
#include "ground/live_feed.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

namespace ground {
namespace {

TelemetryPoint point(double t, bool has_ref = true) {
  TelemetryPoint p;
  p.t_s = t;
  p.tm.v = 0.2;
  p.tm.omega = 0.5;
  p.tm.volts_left = 1.5;
  p.tm.volts_right = -1.25;
  p.tm.state = RL_ST_RUNNING;
  p.tm.flags = RL_TF_SATURATED | RL_TF_INS_OK;
  p.cx = t;  // C moves along x at 1 m/s
  p.cy = 0.5;
  p.has_ref = has_ref;
  p.ref_x = t + 0.001;  // 1 mm behind the reference
  p.ref_y = 0.5;
  p.err_m = 0.001;
  return p;
}

nlohmann::json parse(const std::string& s) {
  return nlohmann::json::parse(s);
}

TEST(LiveFeed, FirstUpdateIsFullThenOnlyWhatChanged) {
  LiveFeed feed;
  feed.set_info({{"mode", "tx"}, {"title", "circle"}});
  feed.set_reference({{0.0, 0.0}, {1.0, 0.0}});
  LiveFeed::Cursor c;
  const nlohmann::json first = parse(feed.update(c));
  EXPECT_EQ(first["type"], "update");
  EXPECT_TRUE(first["full"]);
  EXPECT_EQ(first["info"]["title"], "circle");
  EXPECT_EQ(first["reference"].size(), 2u);
  EXPECT_TRUE(first["points"].empty());
  EXPECT_TRUE(first["now"].is_null());
  // Nothing new: no update at all (a quiet run sends nothing).
  EXPECT_EQ(feed.update(c), "");

  feed.on_point(point(1.0));
  const nlohmann::json next = parse(feed.update(c));
  EXPECT_FALSE(next["full"]);
  EXPECT_FALSE(next.contains("info"));
  EXPECT_FALSE(next.contains("reference"));  // the client has it
  ASSERT_EQ(next["points"].size(), 1u);
  EXPECT_EQ(feed.update(c), "");
}

TEST(LiveFeed, EverythingBetweenTwoUpdatesComesInOne) {
  // 50 Hz telemetry, a client served every 40 ms or slower: each update carries every point
  // since the last (a 1 s stall: one update of 50 points, not 25 queued ones).
  LiveFeed feed;
  LiveFeed::Cursor c;
  (void)feed.update(c);
  for (int i = 0; i < 50; ++i) feed.on_point(point(0.02 * i));
  const nlohmann::json m = parse(feed.update(c));
  ASSERT_EQ(m["points"].size(), 50u);
  EXPECT_DOUBLE_EQ(m["points"][49][0].get<double>(), 0.98);
  EXPECT_EQ(feed.update(c), "");
  // Two clients each get their own: one up to date, one that never had an update.
  LiveFeed::Cursor late;
  const nlohmann::json all = parse(feed.update(late));
  EXPECT_TRUE(all["full"]);
  EXPECT_EQ(all["points"].size(), 50u);
}

TEST(LiveFeed, PointsCloserThanTheIntervalAreNotKeptButUpdateNow) {
  LiveFeed feed({.min_point_interval_s = 0.02});
  feed.on_point(point(0.0));
  feed.on_point(point(0.01));  // 10 ms after: not kept
  feed.on_point(point(0.02));  // 20 ms after the last kept: kept
  EXPECT_EQ(feed.point_count(), 2u);
  LiveFeed::Cursor c;
  const nlohmann::json m = parse(feed.update(c));
  EXPECT_DOUBLE_EQ(m["now"]["t"].get<double>(), 0.02);
}

TEST(LiveFeed, MessageFieldsAndUnits) {
  LiveFeed feed;
  feed.on_point(point(0.5));
  feed.on_point(point(0.6, false));
  LiveLink l;
  l.rtt_ms = 12.3456;
  l.buffer_fill = 30;
  l.buffer_capacity = 64;
  l.crc_errors = 2;
  l.lost_frames = 3;
  feed.set_link(l);
  feed.set_phase("running");
  LiveFeed::Cursor c;
  const nlohmann::json m = parse(feed.update(c));
  // [t, cx, cy, rx, ry, err, v, omega, vl, vr]
  EXPECT_EQ(m["points"][0],
            nlohmann::json::parse("[0.5,0.5,0.5,0.501,0.5,0.001,0.2,0.5,1.5,-1.25]"));
  // Without a reference: rx, ry and err are null, the rest is there.
  EXPECT_EQ(m["points"][1],
            nlohmann::json::parse("[0.6,0.6,0.5,null,null,null,0.2,0.5,1.5,-1.25]"));
  EXPECT_TRUE(m["now"]["err"].is_null());
  EXPECT_EQ(m["now"]["state"], "running");
  EXPECT_EQ(m["now"]["flags"], nlohmann::json::parse(R"(["saturated","ins_ok"])"));
  EXPECT_DOUBLE_EQ(m["link"]["rtt_ms"].get<double>(), 12.346);  // rounded to 1 µs
  EXPECT_EQ(m["link"]["buffer_fill"], 30);
  EXPECT_EQ(m["link"]["buffer_capacity"], 64);
  EXPECT_EQ(m["link"]["crc_errors"], 2);
  EXPECT_EQ(m["link"]["lost_frames"], 3);
  EXPECT_EQ(m["phase"], "running");
  EXPECT_TRUE(m["outcome"].is_null());
  feed.set_outcome("interrupted", "STOP requested", 130);
  const nlohmann::json end = parse(feed.update(c));
  EXPECT_EQ(end["outcome"]["exit_code"], 130);
  EXPECT_EQ(end["outcome"]["outcome"], "interrupted");
}

TEST(LiveFeed, EventsAndNotesOnceEachAndOnlyTheKeptOnesToALateClient) {
  LiveFeed feed({.max_events = 3});
  LiveFeed::Cursor c;
  feed.on_event({1.0, "resend", "2 samples resent", 2});
  feed.note(1.5, "warn", "link lost");
  nlohmann::json m = parse(feed.update(c));
  ASSERT_EQ(m["events"].size(), 2u);
  EXPECT_EQ(m["events"][1]["kind"], "note_warn");
  EXPECT_EQ(m["events"][1]["text"], "link lost");
  for (int i = 0; i < 5; ++i) feed.on_event({2.0 + i, "robot_event", "underrun stop", 1});
  m = parse(feed.update(c));
  // 5 new, 3 kept: the client gets the 3 kept (the last 3), each once.
  ASSERT_EQ(m["events"].size(), 3u);
  EXPECT_DOUBLE_EQ(m["events"][0]["t"].get<double>(), 4.0);
  EXPECT_EQ(feed.update(c), "");
}

TEST(LiveFeed, RobotEventsTheNotesTellAreListedOnceAsTheNote) {
  LiveFeed feed({.robot_events_in_notes = true});
  LiveFeed::Cursor c;
  feed.on_event({0.15, "robot_event", "started", 1});
  feed.note(0.15, "info", "robot event: started (arg 0, detail 0) at robot t=0.150 s");
  feed.on_event({1.0, "resend", "2 samples resent", 2});
  const nlohmann::json m = parse(feed.update(c));
  ASSERT_EQ(m["events"].size(), 2u);
  EXPECT_EQ(m["events"][0]["kind"], "note_info");
  EXPECT_EQ(m["events"][1]["kind"], "resend");
  // Without notes (ground emu's view) the analyzer's entry is the one shown.
  LiveFeed emu;
  LiveFeed::Cursor ce;
  emu.on_event({0.15, "robot_event", "started", 1});
  EXPECT_EQ(parse(emu.update(ce))["events"][0]["kind"], "robot_event");
}

TEST(LiveFeed, ResetAndThinningGiveEveryClientAFullUpdate) {
  LiveFeed feed({.min_point_interval_s = 0, .max_points = 4});
  LiveFeed::Cursor c;
  for (int i = 0; i < 4; ++i) feed.on_point(point(i));
  EXPECT_EQ(parse(feed.update(c))["points"].size(), 4u);
  feed.on_point(point(4));  // 5 > 4: every other point goes -> t 0, 2, 4
  EXPECT_EQ(feed.point_count(), 3u);
  nlohmann::json m = parse(feed.update(c));
  EXPECT_TRUE(m["full"]);
  EXPECT_EQ(m["points"].size(), 3u);
  feed.reset();  // a replay's seek
  m = parse(feed.update(c));
  EXPECT_TRUE(m["full"]);
  EXPECT_TRUE(m["points"].empty());
}

TEST(ViewCommand, TheRunsTokenAndAKnownCommandWithItsValues) {
  std::string why;
  const std::string tok = "0123456789abcdef0123456789abcdef";
  auto cmd = [&](const std::string& text) { return parse_view_command(text, tok, why); };
  ASSERT_TRUE(cmd(R"({"cmd":"stop","token":")" + tok + "\"}"));
  EXPECT_EQ(cmd(R"({"cmd":"estop","token":")" + tok + "\"}")->kind, ViewCommand::Kind::kEstop);
  const auto seek = cmd(R"({"cmd":"seek","t":12.5,"token":")" + tok + "\"}");
  ASSERT_TRUE(seek);
  EXPECT_DOUBLE_EQ(seek->value, 12.5);
  EXPECT_DOUBLE_EQ(cmd(R"({"cmd":"speed","x":8,"token":")" + tok + "\"}")->value, 8.0);

  // Each bad message and what it gets.
  EXPECT_FALSE(cmd(R"({"cmd":"stop"})"));
  EXPECT_EQ(why, "bad token");
  EXPECT_FALSE(cmd(R"({"cmd":"stop","token":"0123456789abcdef0123456789abcdee"})"));
  EXPECT_EQ(why, "bad token");
  EXPECT_FALSE(cmd(R"({"cmd":"stop","token":""})"));
  EXPECT_EQ(why, "bad token");
  EXPECT_FALSE(cmd("stop"));
  EXPECT_EQ(why, "not a JSON object");
  EXPECT_FALSE(cmd(R"({"cmd":"launch","token":")" + tok + "\"}"));
  EXPECT_EQ(why, "unknown command \"launch\"");
  EXPECT_FALSE(cmd(R"({"cmd":"seek","t":-1,"token":")" + tok + "\"}"));
  EXPECT_EQ(why, "seek needs \"t\", a time >= 0 [s]");
  EXPECT_FALSE(cmd(R"({"cmd":"speed","x":16,"token":")" + tok + "\"}"));
  EXPECT_EQ(why, "speed needs \"x\" in [0.25, 8]");
  EXPECT_FALSE(cmd(R"({"cmd":"speed","x":0.125,"token":")" + tok + "\"}"));
}

TEST(ViewRequest, TokenHostAndOrigin) {
  const std::string tok = "abcd";
  const std::vector<std::string> hosts = {"127.0.0.1:8080", "localhost:8080"};
  auto route = [&](std::string_view target, std::string_view host, std::string_view origin = "",
                   bool upgrade = false, std::string_view method = "GET") {
    return route_view_request({method, target, host, origin, upgrade}, tok, hosts);
  };
  EXPECT_EQ(route("/?token=abcd", "127.0.0.1:8080"), ViewRoute::kPage);
  EXPECT_EQ(route("/index.html?x=1&token=abcd", "localhost:8080"), ViewRoute::kPage);
  EXPECT_EQ(route("/ws?token=abcd", "127.0.0.1:8080", "http://127.0.0.1:8080", true),
            ViewRoute::kSocket);
  // No token, a wrong one, a prefix of it: 403.
  EXPECT_EQ(route("/", "127.0.0.1:8080"), ViewRoute::kForbidden);
  EXPECT_EQ(route("/?token=abce", "127.0.0.1:8080"), ViewRoute::kForbidden);
  EXPECT_EQ(route("/?token=abc", "127.0.0.1:8080"), ViewRoute::kForbidden);
  EXPECT_EQ(route("/ws", "127.0.0.1:8080", "", true), ViewRoute::kForbidden);
  // Another local page (its Origin) or a DNS-rebound name (its Host): 403 even with the token.
  EXPECT_EQ(route("/ws?token=abcd", "127.0.0.1:8080", "http://evil.example", true),
            ViewRoute::kForbidden);
  EXPECT_EQ(route("/ws?token=abcd", "127.0.0.1:8080", "http://127.0.0.1:9999", true),
            ViewRoute::kForbidden);
  EXPECT_EQ(route("/?token=abcd", "evil.example:8080"), ViewRoute::kForbidden);
  EXPECT_EQ(route("/?token=abcd", ""), ViewRoute::kForbidden);
  // With the token: unknown paths, a page asked as a socket, other methods.
  EXPECT_EQ(route("/x?token=abcd", "127.0.0.1:8080"), ViewRoute::kNotFound);
  EXPECT_EQ(route("/ws?token=abcd", "127.0.0.1:8080"), ViewRoute::kNotFound);
  EXPECT_EQ(route("/?token=abcd", "127.0.0.1:8080", "", false, "POST"), ViewRoute::kBadMethod);
}

TEST(ViewRequest, QueryValuesAndTokenCompare) {
  EXPECT_EQ(query_value("/ws?token=abc", "token"), "abc");
  EXPECT_EQ(query_value("/ws?a=1&token=abc&b=2", "token"), "abc");
  EXPECT_EQ(query_value("/ws?tokenx=abc", "token"), std::nullopt);
  EXPECT_EQ(query_value("/ws?token=abc#frag", "token"), "abc");
  EXPECT_EQ(query_value("/ws", "token"), std::nullopt);
  EXPECT_EQ(query_value("/ws?token", "token"), "");
  EXPECT_TRUE(token_equal("abc", "abc"));
  EXPECT_FALSE(token_equal("abd", "abc"));
  EXPECT_FALSE(token_equal("", ""));  // an empty token never matches
}

}  // namespace
}  // namespace ground
