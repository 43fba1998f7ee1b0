// A run as MCAP: run-log records in, JSON channels out (see ground/mcap_export.hpp).
#include "ground/mcap_export.hpp"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <utility>

#include "robotlink/messages.h"

namespace ground {

using nlohmann::json;

std::string base64(std::span<const std::uint8_t> bytes) {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const std::uint32_t v =
        (std::uint32_t{bytes[i]} << 16) | (std::uint32_t{bytes[i + 1]} << 8) | bytes[i + 2];
    for (int k = 3; k >= 0; --k) out += kAlphabet[(v >> (6 * k)) & 63];
  }
  if (i + 1 == bytes.size()) {
    const std::uint32_t v = std::uint32_t{bytes[i]} << 16;
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += "==";
  } else if (i + 2 == bytes.size()) {
    const std::uint32_t v = (std::uint32_t{bytes[i]} << 16) | (std::uint32_t{bytes[i + 1]} << 8);
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += '=';
  }
  return out;
}

namespace {

// ---- JSON schemas ---------------------------------------------------------------------
json number(const std::string& description) {
  return {{"type", "number"}, {"description", description}};
}
json integer(const std::string& description) {
  return {{"type", "integer"}, {"description", description}};
}
json boolean(const std::string& description) {
  return {{"type", "boolean"}, {"description", description}};
}
json text(const std::string& description) {
  return {{"type", "string"}, {"description", description}};
}
json object(const std::string& title, const std::string& description, json properties) {
  json o = {
      {"type", "object"}, {"description", description}, {"properties", std::move(properties)}};
  if (!title.empty()) o["title"] = title;
  return o;
}
json time_schema(const std::string& description) {
  return {{"type", "object"},
          {"title", "time"},
          {"description", description},
          {"properties",
           {{"sec", {{"type", "integer"}, {"minimum", 0}}},
            {"nsec", {{"type", "integer"}, {"minimum", 0}, {"maximum", 999999999}}}}}};
}
json vector3(const std::string& description) {
  return object("foxglove.Vector3", description,
                {{"x", number("x coordinate length")},
                 {"y", number("y coordinate length")},
                 {"z", number("z coordinate length")}});
}
json quaternion(const std::string& description) {
  return object("foxglove.Quaternion", description,
                {{"x", number("x value")},
                 {"y", number("y value")},
                 {"z", number("z value")},
                 {"w", number("w value")}});
}
json pose_schema(const std::string& description) {
  return object("foxglove.Pose", description,
                {{"position", vector3("Point denoting position in 3D space")},
                 {"orientation", quaternion("Quaternion denoting orientation in 3D space")}});
}

struct SchemaDef {
  std::string name;
  json schema;
};

// Foxglove's well-known schemas (their names and structure, foxglove/schemas jsonschema), so
// the 3D, Log and plot panels take the topics without configuration.
SchemaDef pose_in_frame() {
  return {"foxglove.PoseInFrame",
          {{"title", "foxglove.PoseInFrame"},
           {"description", "A timestamped pose for an object or reference frame in 3D space"},
           {"type", "object"},
           {"properties",
            {{"timestamp", time_schema("Timestamp of pose")},
             {"frame_id", text("Frame of reference for pose position and orientation")},
             {"pose", pose_schema("Pose in 3D space")}}}}};
}
SchemaDef poses_in_frame() {
  return {"foxglove.PosesInFrame",
          {{"title", "foxglove.PosesInFrame"},
           {"description",
            "An array of timestamped poses for an object or reference frame in 3D space"},
           {"type", "object"},
           {"properties",
            {{"timestamp", time_schema("Timestamp of pose")},
             {"frame_id", text("Frame of reference for pose position and orientation")},
             {"poses",
              {{"type", "array"},
               {"items", pose_schema("A position and orientation in 3D space")},
               {"description", "Poses in 3D space"}}}}}}};
}
SchemaDef frame_transform() {
  return {"foxglove.FrameTransform",
          {{"title", "foxglove.FrameTransform"},
           {"description", "A transform between two reference frames in 3D space"},
           {"type", "object"},
           {"properties",
            {{"timestamp", time_schema("Timestamp of transform")},
             {"parent_frame_id", text("Name of the parent frame")},
             {"child_frame_id", text("Name of the child frame")},
             {"translation", vector3("Translation component of the transform")},
             {"rotation", quaternion("Rotation component of the transform")}}}}};
}
SchemaDef log_schema() {
  json levels = json::array();
  int i = 0;
  for (const char* n : {"UNKNOWN", "DEBUG", "INFO", "WARNING", "ERROR", "FATAL"})
    levels.push_back({{"title", n}, {"const", i++}});
  return {"foxglove.Log",
          {{"title", "foxglove.Log"},
           {"description", "A log message"},
           {"type", "object"},
           {"properties",
            {{"timestamp", time_schema("Timestamp of log message")},
             {"level",
              {{"title", "foxglove.LogLevel"}, {"description", "Log level"}, {"oneOf", levels}}},
             {"message", text("Log message")},
             {"name", text("Process or node name")},
             {"file", text("Filename")},
             {"line", {{"type", "integer"}, {"minimum", 0}, {"description", "Line number"}}}}}}};
}

// ground's own, for what no well-known schema holds. Units are in the names.
SchemaDef telemetry_schema() {
  json flags = {{"value", integer("RL_TF_* bits as sent (PROTOCOL.md)")}};
  for (const char* f : {"params_ok", "gains_ok", "saturated", "underrun", "watchdog", "traj_done",
                        "ctrl_kanayama", "ins_ok", "session"})
    flags[f] = boolean(std::string("RL_TF_") + f);
  return {
      "ground.Telemetry",
      object(
          "ground.Telemetry", "One TELEMETRY frame from the robot, in SI units",
          {{"t_s", number("host time since the run's first byte [s]")},
           {"robot_time_s", number("robot clock [s]")},
           {"traj_time_s", number("trajectory time [s], negative while ARMED")},
           {"seq", integer("frame sequence number")},
           {"session", integer("HELLO_ACKs before this frame (pose frames restart)")},
           {"state", text("robot state: IDLE, READY, ARMED, RUNNING, STOPPING, ...")},
           {"state_code", integer("rl_robot_state")},
           {"pose", object("", "estimated axle midpoint A",
                           {{"x_m", number("x [m]")},
                            {"y_m", number("y [m]")},
                            {"theta_rad", number("heading [rad]")}})},
           {"controlled_point", object("", "estimated controlled point C = A + L (cos, sin)",
                                       {{"x_m", number("x [m]")}, {"y_m", number("y [m]")}})},
           {"velocity", object("", "estimated speeds",
                               {{"v_mps", number("forward speed [m/s]")},
                                {"omega_radps", number("yaw rate [rad/s]")}})},
           {"wheels", object("", "wheel encoders",
                             {{"enc_left", integer("left encoder counts")},
                              {"enc_right", integer("right encoder counts")},
                              {"rate_left_radps", number("left wheel rate [rad/s]")},
                              {"rate_right_radps", number("right wheel rate [rad/s]")}})},
           {"ins", object("", "inertial sensor",
                          {{"yaw_rad", number("yaw [rad]")},
                           {"yaw_rate_radps", number("yaw rate [rad/s]")},
                           {"ax_mps2", number("body-frame x acceleration [m/s^2]")},
                           {"ay_mps2", number("body-frame y acceleration [m/s^2]")}})},
           {"volts", object("", "motor commands",
                            {{"left_v", number("left [V]")}, {"right_v", number("right [V]")}})},
           {"error", object("", "tracking error of C as the robot reports it, p - p_r",
                            {{"x_m", number("x [m]")},
                             {"y_m", number("y [m]")},
                             {"norm_m", number("|p - p_r| [m]")}})},
           {"credit", object("", "setpoint flow control",
                             {{"next_index", integer("next setpoint index wanted")},
                              {"free_slots", integer("free setpoint buffer slots")},
                              {"held_mask", integer("bit i: sample next_index + 1 + i is held")}})},
           {"flags", object("", "RL_TF_* flags, named", flags)}})};
}
SchemaDef reference_schema() {
  return {"ground.Reference",
          object("ground.Reference",
                 "The reference at a telemetry's trajectory time (from the streamed samples)",
                 {{"t_s", number("host time since the run's first byte [s]")},
                  {"traj_time_s", number("trajectory time [s]")},
                  {"valid", boolean("a reference sample covers this time (RUNNING)")},
                  {"x_m", number("p_r x [m]")},
                  {"y_m", number("p_r y [m]")},
                  {"vx_mps", number("pdot_r x [m/s]")},
                  {"vy_mps", number("pdot_r y [m/s]")},
                  {"error_m", number("|C - p_r| recomputed from the pose estimate [m]")}})};
}
SchemaDef setpoints_schema() {
  json sample = object("", "one reference sample",
                       {{"index", integer("sample index")},
                        {"traj_time_s", number("index * period [s]")},
                        {"x_m", number("p_r x [m]")},
                        {"y_m", number("p_r y [m]")},
                        {"vx_mps", number("pdot_r x [m/s]")},
                        {"vy_mps", number("pdot_r y [m/s]")},
                        {"ax_mps2", number("pddot_r x [m/s^2]")},
                        {"ay_mps2", number("pddot_r y [m/s^2]")}});
  return {"ground.Setpoints",
          object("ground.Setpoints", "One SETPOINTS frame sent to the robot",
                 {{"t_s", number("host time since the run's first byte [s]")},
                  {"seq", integer("frame sequence number")},
                  {"first_index", integer("index of the first sample")},
                  {"period_ms", integer("sample period [ms]")},
                  {"count", integer("samples in the frame")},
                  {"end", boolean("RL_SPF_END: the last sample ends the trajectory")},
                  {"samples", {{"type", "array"}, {"items", sample}}}})};
}
SchemaDef event_schema() {
  return {"ground.Event", object("ground.Event", "One EVENT frame from the robot",
                                 {{"t_s", number("host time since the run's first byte [s]")},
                                  {"robot_time_s", number("robot clock [s]")},
                                  {"code", integer("rl_event_code")},
                                  {"name", text("the code's text (PROTOCOL.md)")},
                                  {"arg", integer("code-specific")},
                                  {"detail", integer("code-specific")}})};
}
SchemaDef link_schema() {
  return {"ground.LinkStats",
          object("ground.LinkStats", "The link so far (cumulative counters)",
                 {{"t_s", number("host time since the run's first byte [s]")},
                  {"tx_bytes", integer("bytes sent")},
                  {"rx_bytes", integer("bytes received")},
                  {"tx_frames", integer("frames sent")},
                  {"rx_frames", integer("frames received whole")},
                  {"crc_errors", integer("received frames with a CRC mismatch")},
                  {"cobs_errors", integer("malformed COBS")},
                  {"short_frames", integer("frames too short")},
                  {"oversize", integer("frames too long")},
                  {"bytes_dropped", integer("bytes of rejected frames")},
                  {"unpack_errors", integer("frames whose payload did not unpack")},
                  {"rx_seq_gaps", integer("frames lost robot -> ground (sequence gaps)")},
                  {"pings", integer("PINGs sent")},
                  {"pongs", integer("PONGs received")},
                  {"rtt_ms", number("round trip of the last PING answered [ms]")}})};
}
SchemaDef frame_schema() {
  return {"ground.Frame", object("ground.Frame", "One decoded frame",
                                 {{"t_s", number("host time since the run's first byte [s]")},
                                  {"type", text("message type")},
                                  {"seq", integer("frame sequence number")},
                                  {"text", text("the frame described")}})};
}
SchemaDef raw_schema() {
  return {"ground.RawBytes",
          object("ground.RawBytes", "Bytes as written to / read from the link in one piece",
                 {{"t_s", number("host time since the run's first byte [s]")},
                  {"length", integer("bytes")},
                  {"data", {{"type", "string"}, {"contentEncoding", "base64"}}}})};
}

struct TopicDef {
  const char* topic;
  SchemaDef (*schema)();
};
const std::vector<TopicDef>& topic_defs() {
  static const std::vector<TopicDef> defs = {
      {"/robot/pose", pose_in_frame},
      {"/reference/pose", pose_in_frame},
      {"/reference/path", poses_in_frame},
      {"/tf", frame_transform},
      {"/telemetry", telemetry_schema},
      {"/reference", reference_schema},
      {"/setpoints", setpoints_schema},
      {"/events", event_schema},
      {"/notes", log_schema},
      {"/link", link_schema},
      {"/frames/tx", frame_schema},
      {"/frames/rx", frame_schema},
      {"/raw/tx", raw_schema},
      {"/raw/rx", raw_schema},
  };
  return defs;
}

// "2026-12-12T10:00:00Z" -> seconds since 1970; nullopt when it is not that form.
std::optional<std::int64_t> parse_utc(const std::string& s) {
  std::tm tm{};
  const char* end = strptime(s.c_str(), "%Y-%m-%dT%H:%M:%SZ", &tm);
  if (end == nullptr || *end != '\0') return std::nullopt;
  return static_cast<std::int64_t>(timegm(&tm));
}

mcap::Map flatten(const json& j) {
  mcap::Map m;
  if (!j.is_object()) return m;
  for (auto it = j.begin(); it != j.end(); ++it)
    m.emplace_back(it.key(), it->is_string() ? it->get<std::string>() : it->dump());
  return m;
}

json stamp(std::uint64_t ns) {
  return {{"sec", ns / 1000000000u}, {"nsec", ns % 1000000000u}};
}
json quat_yaw(double yaw) {
  return {{"x", 0.0}, {"y", 0.0}, {"z", std::sin(yaw / 2)}, {"w", std::cos(yaw / 2)}};
}
json pose(double x, double y, double yaw) {
  return {{"position", {{"x", x}, {"y", y}, {"z", 0.0}}}, {"orientation", quat_yaw(yaw)}};
}

constexpr const char* kWorld = "world";
constexpr const char* kRobot = "robot";

}  // namespace

const std::vector<std::string>& McapRunExporter::topics() {
  static const std::vector<std::string> t = [] {
    std::vector<std::string> v;
    for (const TopicDef& d : topic_defs()) v.emplace_back(d.topic);
    return v;
  }();
  return t;
}

McapRunExporter::McapRunExporter(mcap::Writer::Sink sink, const json& header,
                                 const std::string& library, mcap::Compression compression)
    : w_(std::move(sink), "", library, 1u << 20, std::move(compression)),
      analyzer_(AnalyzerOptions{}) {
  std::map<std::string, std::uint16_t> schema_ids;
  for (const TopicDef& d : topic_defs()) {
    SchemaDef s = d.schema();
    auto it = schema_ids.find(s.name);
    if (it == schema_ids.end())
      it = schema_ids.emplace(s.name, w_.add_schema(s.name, "jsonschema", s.schema.dump())).first;
    channel_[d.topic] = w_.add_channel(it->second, d.topic, "json");
  }
  if (header.is_object()) {
    const auto wall = header.find("wall_clock_start");
    const auto mono = header.find("monotonic_start_us");
    if (wall != header.end() && wall->is_string() && mono != header.end() &&
        mono->is_number_integer()) {
      if (const auto sec = parse_utc(wall->get<std::string>()))
        wall_ns_minus_mono_ = *sec * 1000000000 - mono->get<std::int64_t>() * 1000;
    }
  }
  w_.add_metadata("run_header", flatten(header));
}

std::uint64_t McapRunExporter::log_ns(std::uint64_t t_us) const {
  const std::int64_t ns = static_cast<std::int64_t>(t_us) * 1000 + wall_ns_minus_mono_.value_or(0);
  return ns < 0 ? 0 : static_cast<std::uint64_t>(ns);
}

void McapRunExporter::write(const std::string& topic, std::uint64_t t_us, const json& msg) {
  w_.write_message(channel_.at(topic), log_ns(t_us), msg.dump());
}

std::uint64_t McapRunExporter::count(const std::string& topic) const {
  const auto it = channel_.find(topic);
  return it == channel_.end() ? 0 : w_.message_count(it->second);
}

void McapRunExporter::record(runlog::RecordKind kind, std::uint64_t t_us,
                             std::span<const std::uint8_t> payload) {
  if (finished_) return;
  if (kind == runlog::RecordKind::kNote) {
    json note = json::parse(payload.begin(), payload.end(), nullptr, /*allow_exceptions=*/false);
    if (note.is_discarded() || !note.is_object()) return;
    if (note.contains("summary")) {
      summary_ = note["summary"];
      return;
    }
    const std::string level = note.value("level", std::string());
    const int lv = level == "debug"     ? 1
                   : level == "info"    ? 2
                   : level == "warning" ? 3
                   : level == "error"   ? 4
                                        : 0;
    write("/notes", t_us,
          {{"timestamp", stamp(log_ns(t_us))},
           {"level", lv},
           {"message", note.value("text", std::string())},
           {"name", "ground"},
           {"file", ""},
           {"line", 0}});
    return;
  }
  if (kind != runlog::RecordKind::kTx && kind != runlog::RecordKind::kRx) return;
  if (!t0_us_) {
    t0_us_ = t_us;
    next_link_us_ = t_us + 1000000;
  }
  last_t_us_ = std::max(last_t_us_, t_us);
  const double t_s = static_cast<double>(t_us - *t0_us_) / 1e6;
  const bool is_tx = kind == runlog::RecordKind::kTx;
  write(is_tx ? "/raw/tx" : "/raw/rx", t_us,
        {{"t_s", t_s}, {"length", payload.size()}, {"data", base64(payload)}});
  if (is_tx) {
    tx_bytes_ += payload.size();
    tx_dec_.feed(payload, [&](const wire::Frame& f) { on_tx_frame(f, t_us); });
    analyzer_.tx(static_cast<std::int64_t>(t_us), payload);
  } else {
    rx_bytes_ += payload.size();
    rx_dec_.feed(payload, [&](const wire::Frame& f) { on_rx_frame(f, t_us); });
    analyzer_.rx(static_cast<std::int64_t>(t_us), payload);
    for (const TelemetryPoint& p : analyzer_.take_points()) {
      const wire::Telemetry& tm = p.tm;
      // The same bytes decoded by the analyzer and by rx_dec_: the same TELEMETRY frames.
      std::uint16_t seq = 0;
      if (!telemetry_seqs_.empty()) {
        seq = telemetry_seqs_.front();
        telemetry_seqs_.pop_front();
      }
      const std::uint64_t ns = log_ns(t_us);
      write("/robot/pose", t_us,
            {{"timestamp", stamp(ns)}, {"frame_id", kWorld}, {"pose", pose(tm.x, tm.y, tm.theta)}});
      write("/tf", t_us,
            {{"timestamp", stamp(ns)},
             {"parent_frame_id", kWorld},
             {"child_frame_id", kRobot},
             {"translation", {{"x", tm.x}, {"y", tm.y}, {"z", 0.0}}},
             {"rotation", quat_yaw(tm.theta)}});
      json flags = {{"value", tm.flags}};
      const std::pair<const char*, unsigned> bits[] = {{"params_ok", RL_TF_PARAMS_OK},
                                                       {"gains_ok", RL_TF_GAINS_OK},
                                                       {"saturated", RL_TF_SATURATED},
                                                       {"underrun", RL_TF_UNDERRUN},
                                                       {"watchdog", RL_TF_WATCHDOG},
                                                       {"traj_done", RL_TF_TRAJ_DONE},
                                                       {"ctrl_kanayama", RL_TF_CTRL_KANAYAMA},
                                                       {"ins_ok", RL_TF_INS_OK},
                                                       {"session", RL_TF_SESSION}};
      for (const auto& [name, bit] : bits) flags[name] = (tm.flags & bit) != 0;
      write("/telemetry", t_us,
            {{"t_s", p.t_s},
             {"robot_time_s", tm.robot_time_s},
             {"traj_time_s", tm.traj_time_s},
             {"seq", seq},
             {"session", p.session},
             {"state", rl_state_name(tm.state)},
             {"state_code", tm.state},
             {"pose", {{"x_m", tm.x}, {"y_m", tm.y}, {"theta_rad", tm.theta}}},
             {"controlled_point", {{"x_m", p.cx}, {"y_m", p.cy}}},
             {"velocity", {{"v_mps", tm.v}, {"omega_radps", tm.omega}}},
             {"wheels",
              {{"enc_left", tm.enc_left},
               {"enc_right", tm.enc_right},
               {"rate_left_radps", tm.wheel_rate_left},
               {"rate_right_radps", tm.wheel_rate_right}}},
             {"ins",
              {{"yaw_rad", tm.ins_yaw},
               {"yaw_rate_radps", tm.ins_yaw_rate},
               {"ax_mps2", tm.ins_ax},
               {"ay_mps2", tm.ins_ay}}},
             {"volts", {{"left_v", tm.volts_left}, {"right_v", tm.volts_right}}},
             {"error",
              {{"x_m", tm.err_x}, {"y_m", tm.err_y}, {"norm_m", std::hypot(tm.err_x, tm.err_y)}}},
             {"credit",
              {{"next_index", tm.next_index},
               {"free_slots", tm.free_slots},
               {"held_mask", tm.held_mask}}},
             {"flags", flags}});
      write("/reference", t_us,
            {{"t_s", p.t_s},
             {"traj_time_s", tm.traj_time_s},
             {"valid", p.has_ref},
             {"x_m", p.ref_x},
             {"y_m", p.ref_y},
             {"vx_mps", p.ref_vx},
             {"vy_mps", p.ref_vy},
             {"error_m", p.err_m}});
      if (p.has_ref) {
        write("/reference/pose", t_us,
              {{"timestamp", stamp(ns)},
               {"frame_id", kWorld},
               {"pose", pose(p.ref_x, p.ref_y, std::atan2(p.ref_vy, p.ref_vx))}});
      }
    }
  }
  if (t_us >= next_link_us_) {
    link_stats(t_us);
    while (next_link_us_ <= t_us) next_link_us_ += 1000000;
  }
}

void McapRunExporter::on_tx_frame(const wire::Frame& f, std::uint64_t t_us) {
  ++tx_frames_;
  const double t_s = static_cast<double>(t_us - *t0_us_) / 1e6;
  write("/frames/tx", t_us,
        {{"t_s", t_s},
         {"type", rl_type_name(f.type)},
         {"seq", f.seq},
         {"text", wire::describe(f.msg)}});
  if (std::holds_alternative<wire::Hello>(f.msg) && segment_start_us_ && !samples_.empty()) {
    path_message(*segment_start_us_);  // a new session (a resume): a new segment follows
    samples_.clear();
    segment_start_us_.reset();
  } else if (const auto* sp = std::get_if<wire::Setpoints>(&f.msg)) {
    period_ms_ = sp->period_ms;
    json samples = json::array();
    for (std::size_t i = 0; i < sp->samples.size(); ++i) {
      const wire::Setpoint& s = sp->samples[i];
      const std::uint32_t index = sp->first_index + static_cast<std::uint32_t>(i);
      samples_[index] = s;
      samples.push_back({{"index", index},
                         {"traj_time_s", index * (sp->period_ms / 1000.0)},
                         {"x_m", s.x},
                         {"y_m", s.y},
                         {"vx_mps", s.vx},
                         {"vy_mps", s.vy},
                         {"ax_mps2", s.ax},
                         {"ay_mps2", s.ay}});
    }
    write("/setpoints", t_us,
          {{"t_s", t_s},
           {"seq", f.seq},
           {"first_index", sp->first_index},
           {"period_ms", sp->period_ms},
           {"count", sp->samples.size()},
           {"end", sp->end},
           {"samples", samples}});
  } else if (std::holds_alternative<wire::Start>(f.msg)) {
    if (!segment_start_us_) segment_start_us_ = t_us;
  } else if (const auto* ping = std::get_if<wire::Ping>(&f.msg)) {
    ++pings_;
    ping_sent_us_[ping->id] = t_us;
  }
}

void McapRunExporter::on_rx_frame(const wire::Frame& f, std::uint64_t t_us) {
  ++rx_frames_;
  if (last_rx_seq_) {
    const auto gap = static_cast<std::uint16_t>(f.seq - *last_rx_seq_ - 1);
    if (gap < 0x8000) rx_seq_gaps_ += gap;  // a backwards jump (a reset) is no loss
  }
  last_rx_seq_ = f.seq;
  const double t_s = static_cast<double>(t_us - *t0_us_) / 1e6;
  write("/frames/rx", t_us,
        {{"t_s", t_s},
         {"type", rl_type_name(f.type)},
         {"seq", f.seq},
         {"text", wire::describe(f.msg)}});
  if (std::holds_alternative<wire::Telemetry>(f.msg)) telemetry_seqs_.push_back(f.seq);
  if (const auto* ev = std::get_if<wire::Event>(&f.msg)) {
    write("/events", t_us,
          {{"t_s", t_s},
           {"robot_time_s", ev->robot_time_s},
           {"code", ev->code},
           {"name", rl_event_text(ev->code)},
           {"arg", ev->arg},
           {"detail", ev->detail}});
  } else if (const auto* pong = std::get_if<wire::Pong>(&f.msg)) {
    ++pongs_;
    const auto it = ping_sent_us_.find(pong->id);
    if (it != ping_sent_us_.end()) {
      last_rtt_ms_ = static_cast<double>(t_us - it->second) / 1e3;
      ping_sent_us_.erase(it);
    }
  }
}

void McapRunExporter::link_stats(std::uint64_t t_us) {
  const rl_decoder_stats& d = rx_dec_.stats();
  json j = {{"t_s", t0_us_ ? static_cast<double>(t_us - *t0_us_) / 1e6 : 0.0},
            {"tx_bytes", tx_bytes_},
            {"rx_bytes", rx_bytes_},
            {"tx_frames", tx_frames_},
            {"rx_frames", rx_frames_},
            {"crc_errors", d.crc_errors},
            {"cobs_errors", d.cobs_errors},
            {"short_frames", d.short_frames},
            {"oversize", d.oversize},
            {"bytes_dropped", d.bytes_dropped},
            {"unpack_errors", rx_dec_.unpack_errors()},
            {"rx_seq_gaps", rx_seq_gaps_},
            {"pings", pings_},
            {"pongs", pongs_}};
  j["rtt_ms"] = last_rtt_ms_ ? json(*last_rtt_ms_) : json(nullptr);
  write("/link", t_us, j);
}

void McapRunExporter::path_message(std::uint64_t start_t_us) {
  if (samples_.empty()) return;
  // At most ~5000 poses (every k-th sample, and always the last).
  const std::size_t k = std::max<std::size_t>(1, samples_.size() / 5000 + 1);
  json poses = json::array();
  std::size_t i = 0;
  for (auto it = samples_.begin(); it != samples_.end(); ++it, ++i) {
    if (i % k != 0 && std::next(it) != samples_.end()) continue;
    const wire::Setpoint& s = it->second;
    poses.push_back(pose(s.x, s.y, std::atan2(s.vy, s.vx)));
  }
  write("/reference/path", start_t_us,
        {{"timestamp", stamp(log_ns(start_t_us))}, {"frame_id", kWorld}, {"poses", poses}});
}

void McapRunExporter::finish() {
  if (finished_) return;
  if (!samples_.empty()) path_message(segment_start_us_.value_or(t0_us_.value_or(0)));
  if (t0_us_) link_stats(last_t_us_);
  finished_ = true;
  if (summary_) w_.add_metadata("run_summary", flatten(*summary_));
  w_.finish();
}

}  // namespace ground
