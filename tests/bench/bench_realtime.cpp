// Real-time figures of the ground station over a real pty (DESIGN.md section 7: setpoint send
// jitter p99 < 2 ms, ground-side added latency < 1 ms).
//
//   build/tests/bench/bench_realtime [--laps N] [--baseline SECONDS] [--no-log] [--ground PATH]
//
// Set-up: `ground emu --pty` (the real emulator process, bytes paced at 115200 baud) on one
// side of a kernel pseudo-terminal; on the other, in this process, the ground as `ground tx`
// runs it: the one Session driven by the real-time SessionDriver on one io_context, with the
// run log writer and the RunAnalyzer in the byte hook, over the serial link opened on the
// pty's path. A thin Link decorator between the driver and the serial link timestamps every
// read completion and every write (steady_clock), and the io_context is run one handler at a
// time so that the session's requested wake-up is known before every handler.
//
// Definitions (printed with the table):
//   SETPOINTS send-schedule deviation: for each SETPOINTS frame, the time its bytes were
//   handed to the kernel (write(2) issued by the link, measured when the link's write call
//   returns) minus the time the session scheduled it for. Two kinds of send:
//     timer-driven:     scheduled at the session's next_wakeup() in effect when the timer
//                       handler that produced it started (the top-up time it asked for);
//     telemetry-driven: produced while processing received bytes (credit from a telemetry
//                       frame): scheduled at the moment that read completed.
//   Processing latency per telemetry frame: from the completion of the read that brought
//   the last byte of a TELEMETRY frame to the return of the driver's read handler: the frame
//   decoded, the session updated, its replies (if any) handed to the kernel, the log and the
//   analyzer fed and the next read armed.
#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <fmt/core.h>

#include "ground/analysis.hpp"
#include "ground/config.hpp"
#include "ground/gains.hpp"
#include "ground/io/asio.hpp"
#include "ground/io/driver.hpp"
#include "ground/io/link.hpp"
#include "ground/io/runlog_writer.hpp"
#include "ground/session.hpp"
#include "ground/stats.hpp"
#include "ground/trajectory_checks.hpp"
#include "ground/trajectory_spec.hpp"
#include "ground/version.hpp"
#include "ground/wire.hpp"

extern char** environ;

namespace {

using Clock = std::chrono::steady_clock;

double us_since(Clock::time_point epoch, Clock::time_point t) {
  return std::chrono::duration<double, std::micro>(t - epoch).count();
}

// Involuntary context switches of this thread so far: an operation during which this changed
// was preempted by another runnable thread (host load), whatever its code costs.
long preemptions() {
  rusage ru{};
  ::getrusage(RUSAGE_THREAD, &ru);
  return ru.ru_nivcsw;
}

// The timing decorator. Times are microseconds since `epoch` (the SessionDriver's epoch, so
// they compare with the session's next_wakeup()).
class TimingLink final : public ground::io::Link {
 public:
  struct Write {
    double t_call, t_handed;  // [µs] write requested; the link's call returned (write(2) done)
    bool in_read;             // inside a read handler
    double t_read;            // [µs] that read's completion, if in_read
    bool read_telemetry;      // that read completed a TELEMETRY frame (credit)
    bool setpoints = false;   // contains a SETPOINTS frame
    bool preempted = false;   // preempted between the read's completion (or the call) and t_handed
  };
  struct Read {
    double t_done, t_after;  // [µs] read completed; the driver's handler returned
    int telemetry = 0;       // TELEMETRY frames completed by this chunk
    bool wrote = false;      // the handler wrote a reply
    bool preempted = false;  // preempted between t_done and t_after
  };

  TimingLink(std::unique_ptr<ground::io::Link> inner, Clock::time_point epoch)
      : inner_(std::move(inner)), epoch_(epoch) {}

  void async_read_some(std::span<std::uint8_t> buf, Handler h) override {
    inner_->async_read_some(buf, [this, buf, h = std::move(h)](std::error_code ec, std::size_t n) {
      Read r;
      r.t_done = now();
      const long pre = preemptions();
      read_preempt_ = pre;
      if (!ec) {
        rx_dec_.feed(std::span<const std::uint8_t>(buf.data(), n),
                     [&](const ground::wire::Frame& f) {
                       r.telemetry += f.type == RL_MSG_TELEMETRY ? 1 : 0;
                     });
      }
      in_read_ = true;
      t_read_ = r.t_done;
      read_telemetry_ = r.telemetry > 0;
      wrote_in_read_ = false;
      h(ec, n);
      in_read_ = false;
      r.t_after = now();
      r.wrote = wrote_in_read_;
      r.preempted = preemptions() != pre;
      if (!ec) reads.push_back(r);
    });
  }

  void async_write(std::span<const std::uint8_t> data, Handler h) override {
    Write w;
    w.t_call = now();
    const long pre = in_read_ ? read_preempt_ : preemptions();
    w.in_read = in_read_;
    w.t_read = t_read_;
    w.read_telemetry = in_read_ && read_telemetry_;
    tx_dec_.feed(data,
                 [&](const ground::wire::Frame& f) { w.setpoints |= f.type == RL_MSG_SETPOINTS; });
    inner_->async_write(data, std::move(h));
    w.t_handed = now();
    w.preempted = preemptions() != pre;
    wrote_in_read_ |= in_read_;
    writes.push_back(w);
  }

  void close() override { inner_->close(); }
  std::string description() const override { return "timed " + inner_->description(); }
  int native_handle() const noexcept override { return inner_->native_handle(); }

  std::vector<Write> writes;
  std::vector<Read> reads;

 private:
  double now() const { return us_since(epoch_, Clock::now()); }
  std::unique_ptr<ground::io::Link> inner_;
  Clock::time_point epoch_;
  ground::wire::Decoder rx_dec_, tx_dec_;
  bool in_read_ = false, wrote_in_read_ = false, read_telemetry_ = false;
  double t_read_ = 0;
  long read_preempt_ = 0;
};

struct Row {
  std::string name;
  std::vector<double> v;  // [µs]
};

void print_row(const Row& r, const char* target) {
  if (r.v.empty()) {
    fmt::print("  {:<46} {:>6}\n", r.name, 0);
    return;
  }
  double mx = 0;
  for (double x : r.v) mx = std::max(mx, x);
  fmt::print("  {:<46} {:>6} {:>8.3f} {:>8.3f} {:>8.3f} {:>8.3f}  {}\n", r.name, r.v.size(),
             ground::percentile(r.v, 50) / 1e3, ground::percentile(r.v, 99) / 1e3,
             ground::percentile(r.v, 99.9) / 1e3, mx / 1e3, target);
}

struct Emulator {
  pid_t pid = -1;
  std::string pty;
  ~Emulator() {
    if (pid > 0) {
      ::kill(pid, SIGINT);
      int st = 0;
      for (int i = 0; i < 500 && ::waitpid(pid, &st, WNOHANG) == 0; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      if (::waitpid(pid, &st, WNOHANG) == 0) {
        ::kill(pid, SIGKILL);
        ::waitpid(pid, &st, 0);
      }
    }
  }
};

// `ground emu --pty --quiet`, its pty path read from stdout line 1.
bool start_emulator(const std::string& ground, Emulator& e) {
  int fds[2];
  if (::pipe(fds) != 0) return false;
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, fds[1], STDOUT_FILENO);
  posix_spawn_file_actions_addclose(&fa, fds[0]);
  posix_spawn_file_actions_addopen(&fa, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  std::vector<std::string> args{ground, "emu", "--pty", "--quiet"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const int rc = ::posix_spawn(&e.pid, ground.c_str(), &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  ::close(fds[1]);
  if (rc != 0) {
    e.pid = -1;
    ::close(fds[0]);
    return false;
  }
  // Read the first line, with a deadline.
  ::fcntl(fds[0], F_SETFL, O_NONBLOCK);
  const auto end = Clock::now() + std::chrono::seconds(5);
  std::string line;
  while (Clock::now() < end && line.find('\n') == std::string::npos) {
    char c[256];
    const ssize_t n = ::read(fds[0], c, sizeof c);
    if (n > 0)
      line.append(c, static_cast<std::size_t>(n));
    else
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ::close(fds[0]);
  if (line.find('\n') == std::string::npos) return false;
  e.pty = line.substr(0, line.find('\n'));
  return true;
}

// The platform's floor, without any ground code: a thread sleeping to an absolute 20 ms
// schedule (clock_nanosleep) and writing a 96-byte frame (a SETPOINTS frame of 5 samples) to a
// raw pty slave whose master another thread reads. Returns wake-up lateness and write(2) times.
struct Baseline {
  std::vector<double> late_us, write_us;
};
Baseline pty_baseline(double seconds) {
  Baseline b;
  const int master = ::posix_openpt(O_RDWR | O_NOCTTY);
  if (master < 0 || ::grantpt(master) != 0 || ::unlockpt(master) != 0) return b;
  const int slave = ::open(::ptsname(master), O_RDWR | O_NOCTTY | O_NONBLOCK);
  if (slave < 0) {
    ::close(master);
    return b;
  }
  termios t{};
  ::tcgetattr(slave, &t);
  ::cfmakeraw(&t);
  ::tcsetattr(slave, TCSANOW, &t);
  std::atomic<bool> stop{false};
  std::thread reader([&] {
    std::uint8_t buf[512];
    while (!stop.load()) {
      if (::read(master, buf, sizeof buf) <= 0) break;
    }
  });
  std::vector<std::uint8_t> frame(96, 0x55);
  frame.back() = 0;
  timespec next{};
  ::clock_gettime(CLOCK_MONOTONIC, &next);
  const int n = static_cast<int>(seconds / 0.02);
  for (int i = 0; i < n; ++i) {
    next.tv_nsec += 20'000'000;
    if (next.tv_nsec >= 1'000'000'000) {
      next.tv_nsec -= 1'000'000'000;
      ++next.tv_sec;
    }
    ::clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
    timespec a{}, c{};
    ::clock_gettime(CLOCK_MONOTONIC, &a);
    (void)!::write(slave, frame.data(), frame.size());
    ::clock_gettime(CLOCK_MONOTONIC, &c);
    auto us = [](const timespec& x) {
      return static_cast<double>(x.tv_sec) * 1e6 + static_cast<double>(x.tv_nsec) / 1e3;
    };
    b.late_us.push_back(us(a) - us(next));
    b.write_us.push_back(us(c) - us(a));
  }
  stop = true;
  (void)!::write(slave, "x", 1);  // wake the reader
  ::close(slave);                 // and make its next read fail
  reader.join();
  ::close(master);
  return b;
}

std::string config(const std::string& rel) {
  return std::string(GROUND_SOURCE_DIR) + "/config/" + rel;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace ground;
  std::string ground_bin = GROUND_BINARY;
  double laps = 2;
  bool with_log = true;
  bool pin = false;
  double baseline_s = 10;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--laps" && i + 1 < argc) {
      laps = std::stod(argv[++i]);
    } else if (a == "--baseline" && i + 1 < argc) {
      baseline_s = std::stod(argv[++i]);
    } else if (a == "--no-log") {
      with_log = false;
    } else if (a == "--pin") {
      pin = true;
    } else if (a == "--ground" && i + 1 < argc) {
      ground_bin = argv[++i];
    } else {
      fmt::print(stderr,
                 "usage: bench_realtime [--laps N] [--baseline SECONDS] [--no-log] [--pin] "
                 "[--ground PATH]\n");
      return 2;
    }
  }

  const Baseline base = baseline_s > 0 ? pty_baseline(baseline_s) : Baseline{};

  // --pin: the emulator on CPU 1, this process (session, driver, log) on CPU 0. A robot is not a
  // process sharing the ground station's CPU: unpinned, a write that wakes the emulator can hand
  // it the writer's CPU for a scheduler slice.
  const auto set_cpu = [](int cpu) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
    return ::sched_setaffinity(0, sizeof set, &set) == 0;
  };
  if (pin && (std::thread::hardware_concurrency() < 2 || !set_cpu(1))) {
    fmt::print(stderr, "bench_realtime: --pin needs two CPUs\n");
    return 2;
  }
  Emulator emu;
  if (!start_emulator(ground_bin, emu)) {
    fmt::print(stderr, "bench_realtime: cannot start {} emu --pty\n", ground_bin);
    return 1;
  }
  if (pin) set_cpu(0);

  // The session exactly as `ground tx --traj circle --laps N --port PTY` configures it.
  const RobotConfig robot = RobotConfig::load(config("robot.json"));
  const GainsConfig gains = GainsConfig::load(config("gains.json"));
  require_valid(design_gains(gains, &robot), config("gains.json"));
  TrajectorySpec spec;
  spec.laps = laps;
  const Pose2 origin{};
  SessionConfig cfg;
  cfg.params = to_wire(robot);
  cfg.gains = to_wire(gains);
  cfg.trajectory = make_trajectory(spec, &origin);
  check_limits(*cfg.trajectory, robot);
  cfg.anchor_reference = [spec](const Pose2& c) -> std::shared_ptr<const Trajectory> {
    return make_trajectory(spec, &c);
  };
  cfg.tool_major = static_cast<std::uint8_t>(kVersionMajor);
  cfg.tool_minor = static_cast<std::uint8_t>(kVersionMinor);
  cfg.session_id = 0xBE4C0001u;
  Session session(cfg);

  io::asio::io_context io;
  std::error_code ec;
  std::string why;
  io::LinkOptions lopt;
  std::unique_ptr<io::Link> serial = io::open_link(io, emu.pty, lopt, ec, why);
  if (!serial) {
    fmt::print(stderr, "bench_realtime: {}\n", why);
    return 1;
  }
  io::DriverOptions dopt;
  dopt.spec = emu.pty;
  dopt.link = lopt;
  io::SessionDriver driver(io, session, dopt);
  const Clock::time_point epoch = Clock::now() - std::chrono::microseconds(driver.now());
  auto timed = std::make_unique<TimingLink>(std::move(serial), epoch);
  TimingLink* tl = timed.get();
  driver.attach(std::move(timed));

  // What `ground tx` does with every byte: log it and analyse it.
  RunAnalyzer analyzer;
  std::unique_ptr<io::RunLogWriter> log;
  const std::string log_path = fmt::format("/tmp/bench_realtime_{}.glog", ::getpid());
  if (with_log) {
    log = io::RunLogWriter::create(log_path, nlohmann::json{{"tool", "bench_realtime"}}, ec, why);
    if (!log) {
      fmt::print(stderr, "bench_realtime: {}\n", why);
      return 1;
    }
  }
  driver.on_bytes = [&](runlog::RecordKind kind, Micros t, std::span<const std::uint8_t> bytes) {
    if (log) log->record(kind, static_cast<std::uint64_t>(t), bytes);
    if (kind == runlog::RecordKind::kTx) {
      analyzer.tx(t, bytes);
    } else {
      analyzer.rx(t, bytes);
    }
  };
  driver.on_status = [&](Micros) {
    if (log) log->flush_if_due();
  };
  bool finished = false;
  driver.on_done = [&] { finished = true; };

  // One handler at a time; after each, the wake-up the session asked for (the driver arms its
  // timer to exactly that at the end of every pump).
  std::vector<double> timer_dev, tele_dev, bytes_dev, all_dev, calm_dev;
  double wakeup_us = 0;
  driver.start();
  wakeup_us = static_cast<double>(session.next_wakeup());
  const auto wall0 = Clock::now();
  const double limit_s = cfg.trajectory->duration() + 30.0;
  while (!finished && std::chrono::duration<double>(Clock::now() - wall0).count() < limit_s) {
    const std::size_t before = tl->writes.size();
    const double wake_in_effect = wakeup_us;
    if (io.run_one_for(std::chrono::milliseconds(100)) == 0) continue;
    for (std::size_t i = before; i < tl->writes.size(); ++i) {
      const TimingLink::Write& w = tl->writes[i];
      if (!w.setpoints) continue;
      // Scheduled: the first moment the session asked for (its wake-up) or got (a read) control.
      const double dev =
          w.t_handed - (w.in_read ? std::min(wake_in_effect, w.t_read) : wake_in_effect);
      (w.in_read ? (w.read_telemetry ? tele_dev : bytes_dev) : timer_dev).push_back(dev);
      all_dev.push_back(dev);
      if (!w.preempted) calm_dev.push_back(dev);
    }
    if (session.next_wakeup() != std::numeric_limits<Micros>::max())
      wakeup_us = static_cast<double>(session.next_wakeup());
  }
  io.run_for(std::chrono::milliseconds(100));
  if (log) log->close();
  if (with_log) std::filesystem::remove(log_path);

  Row proc{"read done -> processed, replies to the kernel", {}};
  Row proc_reply{"  of which with a reply written", {}};
  Row proc_calm{"  of which not preempted", {}};
  Row write_call{"write: handed to the link -> to the kernel", {}};
  Row write_calm{"  of which not preempted", {}};
  std::size_t tele_frames = 0;
  for (const auto& r : tl->reads) {
    if (r.telemetry == 0) continue;
    tele_frames += static_cast<std::size_t>(r.telemetry);
    proc.v.push_back(r.t_after - r.t_done);
    if (r.wrote) proc_reply.v.push_back(r.t_after - r.t_done);
    if (!r.preempted) proc_calm.v.push_back(r.t_after - r.t_done);
  }
  for (const auto& w : tl->writes) {
    write_call.v.push_back(w.t_handed - w.t_call);
    if (!w.preempted) write_calm.v.push_back(w.t_handed - w.t_call);
  }

  const RunSummary s = analyzer.summary();
  double load[3] = {0, 0, 0};
  (void)::getloadavg(load, 3);
  fmt::print(
      "ground real-time benchmark: ground emu --pty (paced 115200 baud) <-> Session + "
      "SessionDriver\n");
  fmt::print("over {} ({} log), circle r 0.5 m at 0.2 m/s, {} lap(s), {:.1f} s reference\n",
             emu.pty, with_log ? "with" : "without", laps, cfg.trajectory->duration());
  fmt::print(
      "run: {} ({}), {} telemetry frames, crc errors {}, lost frames {}, rtt p50 {:.1f} ms\n",
      outcome_name(session.outcome()), session.outcome_text(), s.telemetry, s.rx_decoder.crc_errors,
      s.rx_seq_gaps, s.rtt_p50_ms);
  fmt::print("host: {} cpus, load average {:.2f} {:.2f} {:.2f}; {}\n\n",
             std::thread::hardware_concurrency(), load[0], load[1], load[2],
             pin ? "emulator pinned to CPU 1, session to CPU 0" : "not pinned (--pin to pin)");
  fmt::print("  {:<46} {:>6} {:>8} {:>8} {:>8} {:>8}\n", "[ms]", "n", "p50", "p99", "p99.9", "max");
  fmt::print("SETPOINTS send-schedule deviation (t_kernel - t_scheduled)\n");
  print_row({"from the session's timer", timer_dev}, "");
  print_row({"on the read bringing a TELEMETRY (credit)", tele_dev}, "");
  print_row({"on the read of other bytes (top-up due)", bytes_dev}, "");
  print_row({"all SETPOINTS frames", all_dev}, "target p99 < 2 ms");
  print_row({"  of which not preempted", calm_dev}, "");
  fmt::print("ground-side processing latency per telemetry frame ({} frames)\n", tele_frames);
  print_row(proc, "target p99 < 1 ms");
  print_row(proc_reply, "");
  print_row(proc_calm, "");
  fmt::print("writes\n");
  print_row(write_call, "");
  print_row(write_calm, "");
  if (!base.late_us.empty()) {
    fmt::print(
        "platform floor, no ground code ({:.0f} s: sleep to a 20 ms schedule, write 96 B to a "
        "pty)\n",
        baseline_s);
    print_row({"clock_nanosleep wake-up lateness", base.late_us}, "");
    print_row({"write(2) of 96 bytes to the pty slave", base.write_us}, "");
  }
  fmt::print(
      "\nDefinitions. Send-schedule deviation of a SETPOINTS frame: the time its bytes were handed "
      "to the\n"
      "kernel (the link's write call returned, write(2) done) minus the time the send was "
      "scheduled: the\n"
      "session's next_wakeup() in effect (the time it asked to be woken to top up) for a frame "
      "produced\n"
      "by the timer; for a frame produced while processing received bytes (Session::on_bytes also "
      "runs\n"
      "what is due), the earlier of that wake-up and the completion of the read.\n"
      "Processing latency: from the completion of the read that brought the last byte of a "
      "TELEMETRY frame\n"
      "to the return of the driver's read handler (frame decoded, session updated, replies handed "
      "to the\n"
      "kernel, run log and analyzer fed, next read armed). steady_clock, one io_context, one "
      "thread.\n"
      "\"Not preempted\": no involuntary context switch of the thread (getrusage) during the "
      "interval. A\n"
      "write that wakes the emulator may be preempted by it (cheap); on a loaded host another "
      "process\n"
      "can take the CPU for a whole scheduler slice (about 3 ms), which is host load, not the "
      "code.\n"
      "Run under SCHED_FIFO (chrt -f 10 bench_realtime, inherited by the emulator) to see the "
      "figures\n"
      "without host load.\n");
  return session.outcome() == Outcome::kCompleted ? 0 : 1;
}
