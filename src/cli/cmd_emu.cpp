// ground emu (--pty | --port PATH | --listen tcp://HOST:PORT) [--scenario NAME]: the emulated
// robot (its real firmware on the simulated plant) served in real time on a byte link.
//
// With --pty the path a client opens (e.g. `ground tx --port /dev/pts/5`) is printed alone
// on the first line of stdout (everything else goes to stderr), so scripts can read it:
//   PTY=$(ground emu --pty | head -n1)
#include <fmt/core.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <optional>

#include "command.hpp"
#include "ground/config.hpp"
#include "ground/emu/scenario.hpp"
#include "ground/emu_rt/emu_server.hpp"
#include "ground/io/asio.hpp"
#include "ground/io/paced.hpp"
#include "ground/io/pty.hpp"
#include "ground/io/runlog_writer.hpp"
#include "ground/io/serial.hpp"
#include "ground/io/tcp.hpp"
#include "ground/stats.hpp"
#include "options.hpp"
#include "resolve.hpp"
#include "run.hpp"
#include "view.hpp"

namespace ground::cli {
namespace {

struct EmuArgs {
  RobotArgs robot;
  LinkArgs link;
  EmulatorArgs emu;
  double duration_s = 0;
  ViewArgs view;  // --view: what crosses the link, live
};

void run_emu(const EmuArgs& a, Context& ctx) {
  const int modes =
      (a.link.pty ? 1 : 0) + (a.link.port.empty() ? 0 : 1) + (a.link.listen.empty() ? 0 : 1);
  if (modes != 1)
    throw Exit(kExitUsage, "give exactly one of --pty, --port PATH, --listen tcp://HOST:PORT");
  if (!io::is_standard_baud(a.link.baud)) throw Exit(kExitUsage, io::baud_error_text(a.link.baud));
  const std::string robot_path = find_config(a.robot.robot_file, "robot.json");
  const RobotConfig robot = RobotConfig::load(robot_path);
  emu::Scenario scenario = resolve_scenario(a.emu.scenario, robot, a.emu.seed);
  // A robot runs the control period its SET_PARAMS gives (the ground's robot.json); the
  // scenario's is what the in-process runs tell theirs.
  if (scenario.control_period_ms) {
    diag::warn(
        "scenario {}: control_period_ms {} applies to in-process runs only (tx --emulate, "
        "bench); this emulated robot runs the period the ground's SET_PARAMS gives it (its "
        "robot.json's control_period_ms)",
        scenario.name, *scenario.control_period_ms);
  }
  check_truth_log(a.emu.truth_log);
  io::ListenOptions lopt;
  lopt.allow_non_loopback = a.link.allow_remote;
  if (!a.link.listen.empty())
    (void)io::parse_listen_spec(a.link.listen, lopt);  // ConfigError -> exit 2

  if (a.view.given()) (void)view_options(a.view);

  io::asio::io_context io;
  emu_rt::EmuServer server(io, scenario);
  // --view: the link's bytes through a run analyzer, as the ground would see them (what it
  // sends, what it receives), into the live view; a new analysis for each client.
  std::unique_ptr<LiveView> view;
  std::unique_ptr<RunAnalyzer> analyzer;
  std::size_t shown_samples = 0;
  if (a.view.given()) {
    view = std::make_unique<LiveView>(
        io, a.view,
        nlohmann::json{{"mode", "emu"},
                       {"title", fmt::format("emulator, scenario {}", scenario.name)}});
    server.on_link_bytes = [&](bool from_ground, Micros t, std::span<const std::uint8_t> b) {
      if (!analyzer) {
        if (!from_ground) return;  // the robot's bytes before a client speaks go nowhere
        view->feed().reset();
        analyzer = std::make_unique<RunAnalyzer>(AnalyzerOptions{.keep_points = false});
        analyzer->set_observer(&view->feed());
        shown_samples = 0;
      }
      if (from_ground)
        analyzer->tx(t, b);
      else
        analyzer->rx(t, b);
    };
    view->server().before_update = [&] {
      LiveFeed& f = view->feed();
      // A pty is served from the start: a client shows itself by its bytes.
      f.set_phase(!server.connected() ? "no client" : analyzer ? "serving" : "waiting for bytes");
      if (!analyzer) return;
      f.set_link(analyzer->live_link());
      // The reference as far as the client has streamed it.
      if (analyzer->samples().size() != shown_samples) {
        shown_samples = analyzer->samples().size();
        std::vector<std::array<double, 2>> ref;
        for (const auto& s : analyzer->samples())
          if (s) ref.push_back({s->x, s->y});
        f.set_reference(std::move(ref));
      }
    };
  }
  std::unique_ptr<io::RunLogWriter> truth;
  if (!a.emu.truth_log.empty()) {
    RunTarget t;
    t.emulate = true;
    t.scenario = scenario;
    nlohmann::json header = base_header(ctx.argv, t);
    header["truth_log"] = true;
    header["robot"] = robot.to_json();
    std::error_code ec;
    std::string why;
    truth = io::RunLogWriter::create(a.emu.truth_log, header, ec, why);
    if (!truth) throw Exit(kExitUsage, why);
  }
  RunningStats err;
  server.on_truth = [&](const emu::Truth& t) {
    if (truth)
      truth->record(runlog::RecordKind::kTruth, static_cast<std::uint64_t>(t.t_s * 1e6),
                    emu::encode_truth(t));
    if (t.has_ref) err.add(t.err_m);
  };

  auto wrap = [&](std::unique_ptr<io::Link> link) -> std::unique_ptr<io::Link> {
    if (a.link.no_pace) return link;
    return std::make_unique<io::PacedLink>(io, std::move(link), a.link.baud);
  };
  auto say = [](const std::string& s) { diag::info("{}", s); };

  std::unique_ptr<io::TcpAcceptor> acceptor;
  std::function<void()> accept_next;
  std::error_code ec;
  std::string why;
  if (a.link.pty) {
    io::PtyPair pair = io::open_pty_pair(ec, a.link.baud);
    if (ec) throw Exit(kExitLink, fmt::format("cannot create a pseudo-terminal: {}", ec.message()));
    const std::string path = pair.slave_path;
    server.serve(wrap(std::make_unique<io::PtyLink>(io, std::move(pair))));
    fmt::print("{}\n", path);
    std::fflush(stdout);
    say(fmt::format("serving on {} (scenario {}, {} baud{}); Ctrl-C stops", path, scenario.name,
                    a.link.baud, a.link.no_pace ? ", unpaced" : ""));
  } else if (!a.link.port.empty()) {
    io::LinkOptions lo;
    lo.baud = a.link.baud;
    auto link = io::open_serial(io, a.link.port, lo, ec, why);
    if (!link) throw Exit(kExitLink, why);
    server.serve(wrap(std::move(link)));
    fmt::print("{}\n", a.link.port);
    std::fflush(stdout);
    say(fmt::format("serving on {} (scenario {}, {} baud)", a.link.port, scenario.name,
                    a.link.baud));
  } else {
    acceptor = io::TcpAcceptor::open(io, a.link.listen, lopt, ec, why);
    if (!acceptor) throw Exit(kExitLink, why);
    const std::string where = fmt::format(
        "tcp://{}:{}", io::parse_listen_spec(a.link.listen, lopt).host, acceptor->port());
    accept_next = [&] {
      acceptor->async_accept([&](std::error_code aec, std::unique_ptr<io::Link> link) {
        if (aec) return;
        if (server.connected()) {
          say("refused a second client: one is connected (one robot, one ground station)");
          server.serve(std::move(link));  // closes it
        } else {
          say("client connected");
          server.serve(wrap(std::move(link)));
        }
        accept_next();
      });
    };
    accept_next();
    fmt::print("{}\n", where);
    std::fflush(stdout);
    say(fmt::format("listening on {} (scenario {})", where, scenario.name));
  }
  server.on_client_gone = [&](std::error_code gone) {
    say(fmt::format("client gone ({})", gone.message()));
    analyzer.reset();  // the next client's run is analysed afresh
  };

  io::asio::signal_set signals(io, SIGINT, SIGTERM);
  int signal_number = 0;
  signals.async_wait([&](const boost::system::error_code& sec, int sig) {
    if (sec) return;
    signal_number = sig;
    server.stop();
    if (acceptor) acceptor->close();
    if (view) view->server().finish();
    io.stop();
  });
  io::asio::steady_timer limit(io);
  if (a.duration_s > 0) {
    limit.expires_after(std::chrono::milliseconds(static_cast<long>(a.duration_s * 1000)));
    limit.async_wait([&](const boost::system::error_code& lec) {
      if (lec) return;
      server.stop();
      if (acceptor) acceptor->close();
      if (view) view->server().finish();
      io.stop();
    });
  }
  server.start();
  io.run();
  if (truth) truth->close();
  const auto& st = server.stats();
  say(
      fmt::format("stopped{}: {:.1f} s emulated, {} client(s) ({} refused), rx {} B, tx {} B, "
                  "late ticks {}, "
                  "true error rms {:.2f} mm "
                  "max {:.2f} mm while a reference was active",
                  signal_number ? fmt::format(" by signal {}", signal_number) : std::string(),
                  static_cast<double>(st.steps) / 1000.0, st.clients, st.refused, st.rx_bytes,
                  st.tx_bytes, st.late_ticks, err.rms() * 1e3, err.max() * 1e3));
  ctx.exit_code = kExitOk;
}

void setup(CLI::App& app, Context& ctx) {
  auto a = std::make_shared<EmuArgs>();
  CLI::App* cmd = app.add_subcommand(
      "emu", "Run the emulated robot (real firmware, simulated plant) in real time on a link");
  add_link_options(*cmd, a->link, LinkUse::kServe);
  add_robot_options(*cmd, a->robot, {});
  CLI::App& emu = add_emulator_options(*cmd, a->emu, {});
  add_number_option(emu, "--duration", a->duration_s,
                    "Stop after this many seconds (0: until Ctrl-C)", "", 0.0, 0.0, 1e6);
  add_view_options(*cmd, a->view);
  cmd->callback([a, &ctx] { run_emu(*a, ctx); });
}

GROUND_COMMAND("emu", setup);

}  // namespace
}  // namespace ground::cli
