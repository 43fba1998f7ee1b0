// The ground session: handshake, configuration, streaming, stop — sans-I/O.
//
// A state machine fed received bytes and the current time; it hands back bytes to send and
// the next time it wants to be woken. It never reads a clock and never touches a port: the
// Asio driver (src/io) runs it in real time over a link, the emulator (src/emu) runs the very
// same object in virtual time. Times are host monotonic microseconds, passed in.
//
// Protocol behaviour (protocol/PROTOCOL.md): HELLO (retried) -> HELLO_ACK with a version and
// capability check; SET_PARAMS and SET_GAINS each ACKed, retried `ack_tries` times
// `retry_interval` apart, a NACK ends the session as kRefused; pre-fill the robot's setpoint
// buffer, confirm it from telemetry, START (ACKed); while running keep `lead` seconds of
// reference ahead of the robot, bounded by the credit telemetry reports (next_index and
// free_slots), resending only the samples the robot lacks (selective repeat, by telemetry's
// held_mask: those sent before a sample shown held; on the robot's SETPOINT_GAP event; when
// telemetry received worst-RTT + 2 telemetry periods + 20 ms after a sample was sent does not
// show it; blindly, every such timeout, while no telemetry comes), in shorter frames and
// several copies near their deadline when the link loses frames; PING every `ping_interval` for
// round trip and clock offset; HEARTBEAT when nothing was sent for `heartbeat_idle`; at the end
// STOP and wait until the robot reports STOPPED. No frame for `link_timeout` is a lost link: the
// driver may reopen the port and call link_reopened(); with `resume`, the rest of the reference
// (from the point nearest to where the robot came to rest) is turned into the robot's new odometry
// frame (it restarts at every accepted HELLO) and re-anchored at the robot.
//
// Inside, the session is its phases and their dispatch (src/core/session.cpp) over parts with
// their own tests, in ground/session/: the setpoint stream (setpoint_stream.hpp), the
// acknowledged-request tracker (requests.hpp), resume planning (resume.hpp), the link meter
// (link_meter.hpp) and the timer table that answers next_wakeup() (timers.hpp). It keeps no
// tracking statistics: the run analyzer (ground/analysis.hpp) computes the run's figures.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "ground/session/budget.hpp"
#include "ground/session/link_meter.hpp"
#include "ground/session/requests.hpp"
#include "ground/session/resume.hpp"
#include "ground/session/setpoint_stream.hpp"
#include "ground/session/timers.hpp"
#include "ground/trajectory.hpp"
#include "ground/wire.hpp"

namespace ground {

struct SessionConfig {
  rl_set_params params{};  // uploaded with SET_PARAMS (lookahead_m: anchoring and resuming at C)
  rl_set_gains gains{};    // uploaded with SET_GAINS
  // Reference of the controlled point, sampled every period_ms and streamed.
  std::shared_ptr<const Trajectory> trajectory;
  // When set, the reference is rebuilt just before streaming, anchored at the robot's
  // controlled point and heading from its telemetry (`trajectory` then only serves validation).
  std::function<std::shared_ptr<const Trajectory>(const Pose2& robot_c)> anchor_reference;
  std::uint16_t period_ms = 20;        // [ms] setpoint sample period
  double lead_s = 0.8;                 // [s] reference kept buffered ahead of the robot
  std::uint16_t start_delay_ms = 100;  // [ms] START delay
  // [s] with a robot that has an INS (HELLO_ACK capability INS), START is sent no sooner than
  // this after the HELLO_ACK: the robot stands still meanwhile, and the longer it does, the
  // better its INS yaw offset is averaged (our firmware, fw_estimator.h). 0: no wait.
  double align_s = 2.0;
  double stop_decel_mps2 = 1.0;    // [m/s^2] STOP deceleration
  unsigned samples_per_frame = 5;  // SETPOINTS batch size (<= RL_SETPOINTS_MAX)
  int hello_tries = 5;
  int ack_tries = 10;
  Micros retry_interval_us = 300'000;  // between tries of HELLO, SET_*, START, STOP
  Micros link_timeout_us = 1'000'000;  // no frame from the robot for this long: link lost
  Micros ping_interval_us = 1'000'000;
  Micros heartbeat_idle_us = 100'000;  // send HEARTBEAT when nothing was sent for this long
  Micros send_interval_us = 50'000;    // at most this long between setpoint top-ups
  Micros stop_timeout_us = 5'000'000;  // wait this long for STOPPED after STOP is ACKed
  Micros done_timeout_us = 3'000'000;  // after the reference ends, wait this long for TRAJ_DONE
  // Every phase has a deadline (PROTOCOL.md 8.6): the prefill must be confirmed and a resync
  // (the robot at rest after a reopen) seen within phase_timeout; a run must report TRAJ_DONE
  // within start_delay + the reference's duration + done_timeout of START's ACK, on the
  // ground's clock, whatever trajectory time the robot reports.
  Micros phase_timeout_us = 5'000'000;
  // After a lost link, a robot that does not answer HELLO on the reopened link is given this
  // long from the loss (the link is reopened again and HELLO tried again meanwhile), then the
  // run ends as link lost. The driver's --reopen-for.
  Micros reopen_window_us = 5'000'000;
  // With no frame from the robot for this long [µs], a user's interrupt ends the session at once
  // (exit 130): the robot's own watchdog stops it. 0 = the robot's watchdog_ms.
  Micros silent_interrupt_us = 0;
  // [s] the run's error statistics count from this trajectory time on. Not used by the session:
  // it is the run's setting, written to the log header for the analyzer (ground/analysis.hpp).
  double settle_s = 2.0;
  // [B/s] the link's byte rate each way (the link plan's): setpoint frames are paced to
  // kPaceFraction of it, with a burst of 100 ms of the line; 0 = unpaced.
  double link_byte_rate = 0;
  bool resume = false;         // after a reopened link, re-anchor and continue
  double resume_ramp_s = 1.0;  // [s] speed ramp of a resumed reference
  std::uint32_t session_id = 1;
  std::uint8_t tool_major = 0, tool_minor = 0;

  // @throws ConfigError naming the field when a value is unusable.
  void validate() const;
};

// The link plan (PROTOCOL.md 9) for cfg's wanted telemetry period, sample period, frame size and
// top-up interval on a line of byte_rate each way (max_sample_period_ms: the coarsest sample
// period allowed), applied to cfg: those four and link_byte_rate; a plan that changed them also
// lengthens lead_s so that a lost sample is found (two telemetry periods) and resent (a frame's
// time) before the robot needs it. Empty, cfg unchanged and `why` set when no choice fits.
std::optional<detail::LinkPlan> plan_session_link(SessionConfig& cfg, double byte_rate,
                                                  unsigned max_sample_period_ms, std::string& why);

enum class Phase {
  kIdle,      // start() not called yet
  kHello,     // waiting for HELLO_ACK
  kParams,    // waiting for the SET_PARAMS ACK
  kGains,     // waiting for the SET_GAINS ACK
  kResync,    // (resume) waiting for telemetry showing the robot at rest
  kPrefill,   // buffer pre-filled, waiting for telemetry to confirm it
  kStart,     // waiting for the START ACK
  kRunning,   // streaming
  kStopping,  // STOP sent, waiting for STOPPED
  kLinkLost,  // no frames from the robot; the driver may reopen and call link_reopened()
  kDone,      // finished; see outcome()
};
const char* phase_name(Phase p);

enum class Outcome {
  kPending,      // not finished
  kCompleted,    // trajectory done, robot stopped
  kLinkLost,     // link lost (and not resumed)
  kRefused,      // the robot NACKed the version, params, gains or START
  kFaulted,      // the robot stopped itself (watchdog, underrun) or did not stop when told
  kInterrupted,  // request_stop()/request_estop()
};
const char* outcome_name(Outcome o);

// A notable thing that happened, for the status display and the run log.
struct SessionNote {
  Micros t_us;
  enum class Level { kInfo, kWarn, kError } level;
  std::string text;
};

// What the session knows of the robot's run from telemetry, for its own decisions and for
// display. The run's figures (tracking error, saturation, cost) are not here: the run analyzer
// (ground/analysis.hpp) computes them from the bytes, live and in replay alike.
struct TrackStats {
  std::optional<wire::Telemetry> last;  // the last TELEMETRY
  Micros last_rx_us = 0;                // when it arrived
  unsigned buffer_capacity = 0;         // from HELLO_ACK
  unsigned buffer_fill = 0;             // capacity - free_slots, last
  double traj_time_s = 0;               // robot's trajectory time, last [s]
  double progress_s = 0;                // overall progress including resumed segments [s]
  double duration_s = 0;                // overall reference duration [s]
  std::vector<wire::Event> events;      // every EVENT from the robot
};

// NACKs of this session's SETPOINTS taken as frames damaged on the link (PROTOCOL.md 8.4): the
// next one ends the run as refused.
inline constexpr unsigned kDamagedSetpointNacks = 2;

class Session {
 public:
  // @throws ConfigError (via SessionConfig::validate()).
  explicit Session(SessionConfig cfg);

  // Begin the handshake at time now.
  void start(Micros now);
  // Bytes received from the link, in order, at time now.
  void on_bytes(std::span<const std::uint8_t> bytes, Micros now);
  // Timers: call at or after next_wakeup() (calling earlier is harmless).
  void on_timer(Micros now);
  // The earliest time the session wants on_timer(); INT64_MAX when done.
  Micros next_wakeup() const { return wakeup_; }

  // Bytes to transmit, in order; the caller sends all of them. Clears the buffer.
  std::vector<std::uint8_t> take_output();
  bool has_output() const { return !tx_.empty(); }
  // Notes since the last call.
  std::vector<SessionNote> take_notes();

  // Ctrl-C: a controlled STOP (first call), ESTOP (second call).
  void request_stop(Micros now);
  void request_estop(Micros now);
  // The transport reported a disconnect (EOF, EIO, ...): the link is lost now, without waiting
  // for link_timeout.
  void link_failed(Micros now, const std::string& why);
  // The driver reopened the link after kLinkLost: handshake again (and resume if configured).
  void link_reopened(Micros now);
  // The driver gave up reopening the link.
  void link_abandoned(Micros now);

  Phase phase() const { return phase_; }
  bool done() const { return phase_ == Phase::kDone; }
  Outcome outcome() const { return outcome_; }
  const std::string& outcome_text() const { return outcome_text_; }
  const SessionConfig& config() const { return cfg_; }
  const LinkStats& link() const;
  const TrackStats& track() const { return track_; }
  std::optional<wire::HelloAck> robot() const { return hello_ack_; }

  // The reference currently streamed (changes on resume) and its offset in the overall run.
  const Trajectory& segment() const { return *stream_.reference(); }
  double segment_offset_s() const { return segment_offset_s_; }

  // Called for every valid frame received (decoded, before the session acts on it, in any phase),
  // for observers. Frames sent are not reported here: take_output() has their bytes.
  std::function<void(const wire::Frame&, Micros)> on_frame_rx;

 private:
  void handle_frame(const wire::Frame& f, Micros now);
  void handle_hello_ack(const wire::HelloAck& ack, Micros now);
  void handle_telemetry(const wire::Telemetry& t, Micros now);
  void handle_ack(std::uint16_t seq, std::uint8_t type, Micros now);
  void handle_nack(const wire::Nack& n, Micros now);
  void handle_event(const wire::Event& e, Micros now);
  void resume_at(const wire::Telemetry& t, Micros now);  // kResync: the robot is at rest

  std::uint16_t send(const wire::Message& m, Micros now);
  void send_acked(wire::Message m, Micros now);  // a request, tracked until its ACK
  void retry(Micros now);                        // Timer::kRetry expired
  void begin_hello(Micros now);  // phase kHello, a flushing 0x00 and the first HELLO
  void begin_prefill(Micros now);
  // How a run ends (session_stop.cpp).
  void enter_stopping(Micros now, Outcome outcome, std::string why);
  void finish(Micros now, Outcome outcome, std::string why);
  void stop_timed_out(Micros now);                            // Timer::kStopTimeout, no request
  void phase_deadline(Micros now);                            // Timer::kPhaseDeadline
  void stop_not_acknowledged(std::uint8_t type, Micros now);  // STOP or ESTOP given up on
  void robot_stopped_itself(const wire::Telemetry& t, Micros now);  // while kRunning
  void stopping(const wire::Telemetry& t, Micros now);              // telemetry in kStopping
  void note(Micros now, SessionNote::Level level, std::string text);

  // Setpoint streaming (ground/session/setpoint_stream.hpp).
  bool streaming() const;  // phases in which setpoints are streamed
  bool robot_moving() const;
  double traj_time_estimate(Micros now) const;  // [s]
  detail::StreamConditions stream_conditions(Micros now) const;
  void top_up(Micros now, bool force);
  void resend_lost(Micros now);
  void send_frames(const detail::SetpointStream::Frames& frames,
                   const std::optional<detail::Resent>& said, Micros now);

  // Timers (ground/session/timers.hpp): which count in this phase, and the next wake-up.
  bool live(detail::Timer t) const;
  bool due(detail::Timer t, Micros now) const;
  void schedule(Micros now);

  SessionConfig cfg_;
  detail::SetpointStream stream_;  // the segment streamed now and its transmit state
  detail::RequestTracker requests_;
  detail::TimerTable timers_;
  double segment_offset_s_ = 0;  // overall time at which the segment's t = 0 happens [s]

  Phase phase_ = Phase::kIdle;
  Outcome outcome_ = Outcome::kPending;
  Outcome stop_outcome_ = Outcome::kCompleted;  // outcome once a STOP completes
  std::string outcome_text_;
  std::string stop_reason_;
  bool estop_sent_ = false;
  bool awaiting_anchor_ = false;  // prefill waits for the telemetry that anchors the reference

  // Resume (ground/session/resume.hpp).
  bool resuming_ = false;
  detail::PoseBeforeHello before_hello_;  // the robot in the old odometry frame at the re-HELLO
  Micros lost_at_us_ = 0;                 // when the link was last lost
  Micros outage_since_us_ = -1;           // first loss not yet followed by a HELLO_ACK; -1 none
  bool hello_acked_ = false;              // the current link's HELLO was acknowledged
  std::uint16_t run_first_seq_ = 0;       // the first frame of this session's HELLO
  Micros align_until_us_ = 0;    // START not before (the INS alignment, SessionConfig::align_s)
  unsigned setpoint_nacks_ = 0;  // NACKs of this session's SETPOINTS so far (PROTOCOL.md 8.4)
  Micros lost_last_tx_us_ = 0;   // the last frame sent before that
  Micros reopened_us_ = 0;       // when it was reopened (the first new HELLO)

  wire::Decoder decoder_;
  mutable detail::LinkMeter link_;
  TrackStats track_;
  std::optional<wire::HelloAck> hello_ack_;
  std::vector<std::uint8_t> tx_;
  std::vector<SessionNote> notes_;

  std::uint16_t tx_seq_ = 0;
  mutable double pace_tokens_ = 0;  // [B] the pacing bucket (link_byte_rate)
  mutable Micros pace_at_ = 0;      // when it was last filled
  Micros wakeup_ = 0;
  Micros last_tx_us_ = 0;
  Micros last_rx_us_ = 0;  // any valid frame

  double last_traj_time_s_ = 0;  // robot trajectory time at the last telemetry [s]
  Micros last_traj_rx_us_ = 0;
  bool traj_done_ = false;
};

}  // namespace ground
