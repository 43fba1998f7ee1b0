// ground emu (--pty | --port PATH | --listen tcp://HOST:PORT) [--scenario NAME]: the emulated
// robot (its real firmware on the simulated plant) served in real time on a byte link.
//
// With --pty the path a client opens (e.g. `ground tx --port /dev/pts/5`) is printed alone
// on the first line of stdout (everything else goes to stderr), so scripts can read it:
//   PTY=$(ground emu --pty | head -n1)
#include <fmt/core.h>

#include <cstdio>
#include <filesystem>
#include <optional>

#include "command.hpp"
#include "ground/config.hpp"
#include "ground/emu/scenario.hpp"
#include "ground/io/asio.hpp"
#include "ground/io/emu_server.hpp"
#include "ground/io/paced.hpp"
#include "ground/io/pty.hpp"
#include "ground/io/runlog_writer.hpp"
#include "ground/io/serial.hpp"
#include "ground/io/tcp.hpp"
#include "ground/stats.hpp"
#include "run.hpp"

namespace ground::cli {
namespace {

struct EmuArgs {
  bool pty = false;
  std::string port;
  std::string listen;
  bool allow_remote = false;
  std::string robot_file = "config/robot.json";
  std::string scenario = "nominal";
  std::optional<std::uint64_t> seed;
  unsigned baud = 115200;
  bool no_pace = false;
  std::string truth_log;
  double duration_s = 0;
  bool quiet = false;
};

void run_emu(const EmuArgs& a, Context& ctx) {
  const int modes = (a.pty ? 1 : 0) + (a.port.empty() ? 0 : 1) + (a.listen.empty() ? 0 : 1);
  if (modes != 1) throw Exit(kExitUsage, "give exactly one of --pty, --port PATH, --listen tcp://HOST:PORT");
  if (!io::is_standard_baud(a.baud)) throw Exit(kExitUsage, io::baud_error_text(a.baud));
  const std::string robot_path = find_config(a.robot_file);
  const RobotConfig robot = RobotConfig::load(robot_path);
  const std::string spath = a.scenario.find('/') != std::string::npos || a.scenario.ends_with(".json")
                                ? a.scenario
                                : find_config("config/scenarios/" + a.scenario + ".json");
  emu::Scenario scenario = emu::load_scenario(spath, a.scenario, robot);
  if (a.seed) scenario.seed = *a.seed;
  if (!a.truth_log.empty() && std::filesystem::exists(a.truth_log)) {
    throw Exit(kExitUsage, fmt::format("truth log {} already exists; it is never overwritten", a.truth_log));
  }
  io::ListenOptions lopt;
  lopt.allow_non_loopback = a.allow_remote;
  if (!a.listen.empty()) (void)io::parse_listen_spec(a.listen, lopt);  // ConfigError -> exit 2

  io::asio::io_context io;
  io::EmuServer server(io, scenario);

  std::unique_ptr<io::RunLogWriter> truth;
  if (!a.truth_log.empty()) {
    RunTarget t;
    t.emulate = true;
    t.scenario = scenario;
    nlohmann::json header = base_header(ctx.argv, t);
    header["truth_log"] = true;
    header["robot"] = robot.to_json();
    std::error_code ec;
    std::string why;
    truth = io::RunLogWriter::create(a.truth_log, header, ec, why);
    if (!truth) throw Exit(kExitUsage, why);
  }
  RunningStats err;
  server.on_truth = [&](const emu::Truth& t) {
    if (truth) truth->record(runlog::RecordKind::kTruth, static_cast<std::uint64_t>(t.t_s * 1e6), emu::encode_truth(t));
    if (t.has_ref) err.add(t.err_m);
  };

  auto wrap = [&](std::unique_ptr<io::Link> link) -> std::unique_ptr<io::Link> {
    if (a.no_pace) return link;
    return std::make_unique<io::PacedLink>(io, std::move(link), a.baud);
  };
  auto say = [&](const std::string& s) {
    if (!a.quiet) fmt::print(stderr, "ground emu: {}\n", s);
  };

  std::unique_ptr<io::TcpAcceptor> acceptor;
  std::function<void()> accept_next;
  std::error_code ec;
  std::string why;
  if (a.pty) {
    io::PtyPair pair = io::open_pty_pair(ec, a.baud);
    if (ec) throw Exit(kExitLink, fmt::format("cannot create a pseudo-terminal: {}", ec.message()));
    const std::string path = pair.slave_path;
    server.serve(wrap(std::make_unique<io::PtyLink>(io, std::move(pair))));
    fmt::print("{}\n", path);
    std::fflush(stdout);
    say(fmt::format("serving on {} (scenario {}, {} baud{}); Ctrl-C stops", path, scenario.name, a.baud,
                    a.no_pace ? ", unpaced" : ""));
  } else if (!a.port.empty()) {
    io::LinkOptions lo;
    lo.baud = a.baud;
    auto link = io::open_serial(io, a.port, lo, ec, why);
    if (!link) throw Exit(kExitLink, why);
    server.serve(wrap(std::move(link)));
    fmt::print("{}\n", a.port);
    std::fflush(stdout);
    say(fmt::format("serving on {} (scenario {}, {} baud)", a.port, scenario.name, a.baud));
  } else {
    acceptor = io::TcpAcceptor::open(io, a.listen, lopt, ec, why);
    if (!acceptor) throw Exit(kExitLink, why);
    const std::string where = fmt::format("tcp://{}:{}", io::parse_listen_spec(a.listen, lopt).host, acceptor->port());
    accept_next = [&] {
      acceptor->async_accept([&](std::error_code aec, std::unique_ptr<io::Link> link) {
        if (aec) return;
        say("client connected");
        server.serve(wrap(std::move(link)));
        accept_next();
      });
    };
    accept_next();
    fmt::print("{}\n", where);
    std::fflush(stdout);
    say(fmt::format("listening on {} (scenario {})", where, scenario.name));
  }
  server.on_client_gone = [&](std::error_code gone) { say(fmt::format("client gone ({})", gone.message())); };

  io::asio::signal_set signals(io, SIGINT, SIGTERM);
  int signal_number = 0;
  signals.async_wait([&](const boost::system::error_code& sec, int sig) {
    if (sec) return;
    signal_number = sig;
    server.stop();
    if (acceptor) acceptor->close();
    io.stop();
  });
  io::asio::steady_timer limit(io);
  if (a.duration_s > 0) {
    limit.expires_after(std::chrono::milliseconds(static_cast<long>(a.duration_s * 1000)));
    limit.async_wait([&](const boost::system::error_code& lec) {
      if (lec) return;
      server.stop();
      if (acceptor) acceptor->close();
      io.stop();
    });
  }
  server.start();
  io.run();
  if (truth) truth->close();
  const auto& st = server.stats();
  say(fmt::format("stopped{}: {:.1f} s emulated, {} client(s), rx {} B, tx {} B, late ticks {}, true error rms {:.2f} mm "
                  "max {:.2f} mm while a reference was active",
                  signal_number ? fmt::format(" by signal {}", signal_number) : std::string(),
                  static_cast<double>(st.steps) / 1000.0, st.clients, st.rx_bytes, st.tx_bytes, st.late_ticks,
                  err.rms() * 1e3, err.max() * 1e3));
  ctx.exit_code = kExitOk;
}

void setup(CLI::App& app, Context& ctx) {
  auto a = std::make_shared<EmuArgs>();
  CLI::App* cmd = app.add_subcommand("emu", "Run the emulated robot (real firmware, simulated plant) in real time on a link");
  cmd->add_flag("--pty", a->pty, "Create a pseudo-terminal pair; print the path to open");
  cmd->add_option("--port", a->port, "Serve on an existing tty");
  cmd->add_option("--listen", a->listen, "Serve on tcp://HOST:PORT (loopback unless --allow-remote)");
  cmd->add_flag("--allow-remote", a->allow_remote, "Allow --listen on a non-loopback address");
  cmd->add_option("--robot", a->robot_file, "Robot model the plant deviates from (JSON)")->default_val("config/robot.json");
  cmd->add_option("--scenario", a->scenario, "Scenario: a name in config/scenarios/ or a JSON file")->default_val("nominal");
  cmd->add_option("--seed", a->seed, "Seed (overrides the scenario's)");
  cmd->add_option("--baud", a->baud, "Wire rate the bytes are paced at")->default_val(115200)->check(number_check());
  cmd->add_flag("--no-pace", a->no_pace, "Do not pace bytes at the baud rate");
  cmd->add_option("--truth-log", a->truth_log, "Write the true pose and error (TRUTH records) here");
  cmd->add_option("--duration", a->duration_s, "Stop after this many seconds (0: until Ctrl-C)")->default_val(0.0)
      ->check(number_check())->check(CLI::Range(0.0, 1e6));
  cmd->add_flag("--quiet,-q", a->quiet, "No messages on stderr");
  cmd->callback([a, &ctx] { run_emu(*a, ctx); });
}

GROUND_COMMAND("emu", setup);

}  // namespace
}  // namespace ground::cli
