// The bad-input table of issue 10: one row per case, each run as the real `ground` binary in a
// separate process. A row gives the input (the arguments, with {d} for the test's directory and
// {pty} for a pseudo-terminal the test holds), the exit code, the words the output (stderr and
// stdout) must contain and words it must not. Rows run in order in one directory, so a row may
// read what an earlier row wrote (a log).
//
// Every row also checks that the held pty was not touched: not one byte reached its far end and
// its termios (set to 9600 baud by the test; `ground` would set the run's rate) is unchanged. A
// row whose code is 2 (usage or configuration: "nothing opened or sent") must leave the port so.
//
// What each bad input gets is written in its row; the item number is that of issue 10.
#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <span>

#include "ground/runlog.hpp"
#include "itest.hpp"

namespace ground::itest {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

// The binary under test: GROUND_TABLE_BINARY (to run the table against another build, e.g. the
// one before a fix) or this build's.
const std::string& ground_bin() {
  static const std::string b =
      std::getenv("GROUND_TABLE_BINARY") ? std::getenv("GROUND_TABLE_BINARY") : kGround;
  return b;
}

struct Row {
  std::string item;               // "6: /dev/zero as --robot"
  std::vector<std::string> args;  // after "ground"; {d} = test dir, {pty} = the held pty
  int code;
  std::vector<std::string> words;        // each must appear in stderr + stdout
  std::vector<std::string> absent = {};  // none may appear
  std::string shell = {};  // run through /bin/sh -c "<shell> exec ground ..." (e.g. ulimit)
};

std::string subst(std::string s, const std::string& d, const std::string& pty) {
  for (std::size_t p; (p = s.find("{d}")) != std::string::npos;) s.replace(p, 3, d);
  for (std::size_t p; (p = s.find("{pty}")) != std::string::npos;) s.replace(p, 5, pty);
  return s;
}

std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

speed_t pty_speed(int fd) {
  termios t{};
  ::tcgetattr(fd, &t);
  return ::cfgetospeed(&t);
}

// How long a row may take (GROUND_TABLE_TIMEOUT_S, default 60 s): a row that hangs fails and
// the table goes on, so one run against an old build shows every row that fails there.
std::chrono::seconds row_timeout() {
  const char* s = std::getenv("GROUND_TABLE_TIMEOUT_S");
  return std::chrono::seconds(s ? std::max(1, std::atoi(s)) : 60);
}

// Runs the rows in order; prints one line per row that failed and a count, so the table's
// result reads at a glance (and against GROUND_TABLE_BINARY, which rows an old build fails).
void run_rows(const std::vector<Row>& rows, const std::string& dir, TestPty& pty) {
  int n = 0;
  std::vector<std::string> failed;
  for (const Row& row : rows) {
    std::vector<std::string> argv{ground_bin()};
    for (const auto& a : row.args) argv.push_back(subst(a, dir, pty.path()));
    if (!row.shell.empty()) {
      std::string cmd = row.shell + " exec";
      for (const auto& a : argv) cmd += " " + shell_quote(a);
      argv = {"/bin/sh", "-c", cmd};
    }
    ++n;
    // An old build (GROUND_TABLE_BINARY) runs in the test's directory, beside its config/.
    SpawnOptions where;
    if (std::getenv("GROUND_TABLE_BINARY")) where.cwd = dir;
    const RunOutput r = run(argv, dir + "/out" + std::to_string(n) + ".txt",
                            dir + "/err" + std::to_string(n) + ".txt", row_timeout(), where);
    // Every way the row can fail, each said (the row's output once, at the end).
    std::string why;
    const std::string all = r.err + r.out;
    if (r.timed_out) {
      why += fmt::format("\n  hangs: no exit within {} s", row_timeout().count());
    } else {
      if (!r.status.exited) why += "\n  " + r.status.str();
      if (r.status.code != row.code)
        why += fmt::format("\n  exit code {}, expected {}", r.status.code, row.code);
      for (const auto& w : row.words) {
        const std::string want = subst(w, dir, pty.path());
        if (all.find(want) == std::string::npos) why += "\n  missing words: \"" + want + "\"";
      }
      for (const auto& w : row.absent) {
        const std::string bad = subst(w, dir, pty.path());
        if (all.find(bad) != std::string::npos)
          why += "\n  words that must be absent: \"" + bad + "\"";
      }
    }
    if (const auto b = pty.drain(); !b.empty()) {
      const auto head = std::span(b).first(std::min<std::size_t>(b.size(), 16));
      why += fmt::format("\n  {} bytes reached the held port (the first: {:02x})", b.size(),
                         fmt::join(head, " "));
    }
    if (const speed_t s = pty_speed(pty.slave()); s != B9600)
      why += fmt::format("\n  the held port's termios was changed (speed code {:#o})", s);
    EXPECT_TRUE(why.empty()) << "item " << row.item << ":" << why << "\n  output:\n" << all;
    if (!why.empty()) failed.push_back(row.item + ":" + why);
  }
  std::printf("bad-input table (%s): %zu rows, %zu failed\n", ground_bin().c_str(), rows.size(),
              failed.size());
  for (const auto& f : failed) std::printf("FAILED item %s\n", f.c_str());
}

// A run log made with the project's writer: a header, then the given records.
struct LogRecord {
  runlog::RecordKind kind;
  std::uint64_t t_us;
  std::vector<std::uint8_t> payload;
};
std::vector<std::uint8_t> make_log(const nlohmann::json& header,
                                   const std::vector<LogRecord>& records) {
  std::vector<std::uint8_t> out;
  runlog::append_header(out, header);
  for (const auto& r : records) runlog::append_record(out, r.kind, r.t_us, r.payload);
  return out;
}
std::vector<std::uint8_t> bytes_of(const std::string& s) {
  return {s.begin(), s.end()};
}
void write_bytes(const std::string& path, const std::vector<std::uint8_t>& b) {
  write_file(path, std::string(b.begin(), b.end()));
}

class BadInputTable : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::absolute(test_dir()).string();
    ASSERT_FALSE(pty_.path().empty());
    termios t{};
    ASSERT_EQ(::tcgetattr(pty_.slave(), &t), 0);
    ::cfsetispeed(&t, B9600);
    ::cfsetospeed(&t, B9600);
    ASSERT_EQ(::tcsetattr(pty_.slave(), TCSANOW, &t), 0);
    // A build from before the config search (GROUND_TABLE_BINARY) reads config/ in its working
    // directory: give it the shipped one there, so its rows fail for their own item, not for a
    // missing robot.json. (This build finds ./config first too: the same files either way.)
    if (std::getenv("GROUND_TABLE_BINARY"))
      std::filesystem::create_directory_symlink(kConfig, dir_ + "/config");
  }
  std::string dir_;
  TestPty pty_;
};

const std::string kRobot = kConfig + "robot.json";

TEST_F(BadInputTable, EveryItem) {
  const std::string& d = dir_;
  const std::string robot = slurp(kRobot);
  ASSERT_NE(robot.find("\"mass_kg\": 1.5,"), std::string::npos);
  auto robot_with = [&](const std::string& from, const std::string& to) {
    std::string s = robot;
    s.replace(s.find(from), from.size(), to);
    return s;
  };
  // 5: nesting 100 000 deep in a 200 KB file (a config, and a run log's header).
  write_file(d + "/deep.json", std::string(100000, '[') + std::string(100000, ']'));
  {
    // The header JSON as text, so built by hand: magic, version, flags, length, JSON, CRC.
    const std::string text =
        R"({"tool":"ground","x":)" + std::string(100000, '[') + std::string(100000, ']') + "}";
    std::vector<std::uint8_t> deep;
    runlog::append_header(deep, nlohmann::json::object());
    deep.resize(runlog::kMagicSize + 8);
    deep.insert(deep.end(), text.begin(), text.end());
    const auto len = static_cast<std::uint32_t>(text.size());
    for (int i = 0; i < 4; ++i)
      deep[runlog::kMagicSize + 4 + static_cast<std::size_t>(i)] =
          static_cast<std::uint8_t>(len >> (8 * i));
    const std::uint32_t crc = runlog::crc32(std::span(deep).subspan(runlog::kMagicSize));
    for (int i = 0; i < 4; ++i) deep.push_back(static_cast<std::uint8_t>(crc >> (8 * i)));
    write_bytes(d + "/deep.glog", deep);
  }
  // 6: a FIFO, a directory, a config over the size limit (a sparse 64 MiB file).
  ASSERT_EQ(::mkfifo((d + "/fifo.json").c_str(), 0600), 0);
  std::filesystem::create_directory(d + "/adir");
  {
    const int fd = ::open((d + "/huge.json").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ASSERT_GE(fd, 0);
    ASSERT_EQ(::ftruncate(fd, 64 << 20), 0);
    ::close(fd);
  }
  // 4: a typo on the first line of a waypoint file; a UTF-8 BOM before numbers; a real header.
  write_file(d + "/typo.csv", "0,0x\n1,0\n2,1\n");
  write_file(d + "/bom.csv",
             "\xEF\xBB\xBF"
             "0,0\n1,0\n2,1\n");
  write_file(d + "/header.csv", "x_m,y_m\n0,0\n1,0\n2,1\n");
  write_file(d + "/spec_zero.json", R"({"kind": "waypoints", "file": "/dev/zero"})");
  // 8, 13: 1e309 and a duplicate key in a config.
  write_file(d + "/robot_1e309.json", robot_with("\"mass_kg\": 1.5,", "\"mass_kg\": 1e309,"));
  write_file(d + "/robot_dup.json",
             robot_with("\"mass_kg\": 1.5,", "\"mass_kg\": 1.5, \"mass_kg\": 2.5,"));
  write_file(d + "/plain.txt", "not a tty\n");
  // 8: a CRC-valid NOTE {"summary": 5}; 9: a record at t_us = 2^63.
  const nlohmann::json h = {{"tool", "ground"}};
  write_bytes(d + "/summary5.glog",
              make_log(h, {{runlog::RecordKind::kTx, 1000, {0x00}},
                           {runlog::RecordKind::kNote, 2000, bytes_of(R"({"summary": 5})")}}));
  // 8: CRC-valid NOTEs whose fields are of the wrong type: a note's level, a summary's outcome.
  write_bytes(d + "/level5.glog",
              make_log(h, {{runlog::RecordKind::kTx, 1000, {0x00}},
                           {runlog::RecordKind::kNote, 2000, bytes_of(R"({"level": 5})")}}));
  write_bytes(
      d + "/outcome5.glog",
      make_log(h, {{runlog::RecordKind::kTx, 1000, {0x00}},
                   {runlog::RecordKind::kNote, 2000, bytes_of(R"({"summary": {"outcome": 5}})")}}));
  write_bytes(d + "/t63.glog", make_log(h, {{runlog::RecordKind::kTx, 1000, {0x00}},
                                            {runlog::RecordKind::kRx, 1ull << 63, {0x00}},
                                            {runlog::RecordKind::kRx, 3000, {0x00}}}));
  // 2: an RX record whose payload carries a whole, valid NOTE record (robot bytes shaped like
  // a record), then one bit of the RX record's length damaged: the reader must not deliver the
  // forged NOTE.
  {
    std::vector<std::uint8_t> forged;
    runlog::append_record(forged, runlog::RecordKind::kNote, 1500,
                          bytes_of(R"({"level": "error", "text": "FORGED by the robot"})"));
    std::vector<std::uint8_t> payload(8, 0x11);
    payload.insert(payload.end(), forged.begin(), forged.end());
    payload.resize(payload.size() + 8, 0x22);
    std::vector<std::uint8_t> log = make_log(h, {{runlog::RecordKind::kTx, 1000, {0x00}}});
    const std::size_t rx_at = log.size();
    runlog::append_record(log, runlog::RecordKind::kRx, 2000, payload);
    runlog::append_record(log, runlog::RecordKind::kNote, 3000,
                          bytes_of(R"({"level": "info", "text": "genuine"})"));
    log[rx_at + 2] ^= 0x04;  // one bit of the length (the low byte)
    write_bytes(d + "/forged.glog", log);
  }
  const std::string circle = "--traj=circle";

  const std::vector<Row> rows = {
      // ---- 1: a full disk (48 KiB of file size, RLIMIT_FSIZE): warned at once, summary says
      // the log is incomplete and where it stops, exit 5.
      {"1: log write error (file size limit 48 KiB)",
       {"tx", circle, "--emulate", "--log", "{d}/full.glog"},
       5,
       {"warning: cannot write the run log", "INCOMPLETE", "{d}/full.glog"},
       {},
       "ulimit -f 96;"},
      // ---- 3: the header records --seed, not the scenario's.
      {"3: tx --seed 5 writes seed 5",
       {"tx", circle, "--emulate", "--seed", "5", "--log", "{d}/seed5.glog", "--quiet"},
       0,
       {"completed"}},
      {"3: replay says seed 5", {"replay", "{d}/seed5.glog"}, 0, {"seed 5"}, {"seed 7"}},
      // ---- 4: waypoint CSVs.
      {"4: typo on the first line is an error naming the line",
       {"traj", "waypoints", "--file", "{d}/typo.csv"},
       2,
       {"{d}/typo.csv:1:", "expected two numbers"}},
      {"4: a UTF-8 BOM before numbers: the first waypoint is kept",
       {"traj", "waypoints", "--file", "{d}/bom.csv"},
       0,
       {"3 points"}},
      {"4: a header line that is not numbers is skipped",
       {"traj", "waypoints", "--file", "{d}/header.csv"},
       0,
       {"3 points"}},
      // ---- 5: deep nesting: a named error, no crash.
      {"5: robot file nested 100000 deep",
       {"tx", circle, "--robot", "{d}/deep.json", "--port", "{pty}"},
       2,
       {"{d}/deep.json", "nested deeper than"}},
      {"5: log header nested 100000 deep",
       {"replay", "{d}/deep.glog"},
       2,
       {"{d}/deep.glog", "nested deeper than"}},
      // ---- 6: inputs that are not regular files, or too large.
      {"6: /dev/zero as --robot",
       {"tx", circle, "--robot", "/dev/zero", "--port", "{pty}"},
       2,
       {"/dev/zero: not a regular file"}},
      {"6: a FIFO as --gains",
       {"tx", circle, "--gains", "{d}/fifo.json", "--port", "{pty}"},
       2,
       {"{d}/fifo.json: not a regular file (a FIFO)"}},
      {"6: a huge --robot",
       {"tx", circle, "--robot", "{d}/huge.json", "--port", "{pty}"},
       2,
       {"{d}/huge.json: too large", "MiB"}},
      {"6: /dev/zero as --traj spec file",
       {"tx", "--traj", "/dev/zero", "--port", "{pty}"},
       2,
       {"/dev/zero: not a regular file"}},
      {"6: /dev/zero as --file",
       {"traj", "waypoints", "--file", "/dev/zero"},
       2,
       {"/dev/zero: not a regular file"}},
      {"6: a spec's \"file\": /dev/zero",
       {"traj", "{d}/spec_zero.json"},
       2,
       {"/dev/zero: not a regular file"}},
      {"6: /dev/zero as a log to replay",
       {"replay", "/dev/zero"},
       2,
       {"/dev/zero: not a regular file"}},
      {"6: a FIFO as a log to replay",
       {"replay", "{d}/fifo.json"},
       2,
       {"{d}/fifo.json: not a regular file (a FIFO)"}},
      // ---- 7: bounded duration and sample count.
      {"7: a 10 km line at 1 mm/s",
       {"traj", "line", "--length", "10000", "--speed", "0.001"},
       2,
       {"duration", "longer than"}},
      {"7: 1000 laps of a 1000 m circle at 0.01 m/s",
       {"traj", "circle", "--radius", "1000", "--laps", "1000", "--speed", "0.01"},
       2,
       {"duration", "longer than"}},
      // ---- 8: JSON errors name the file (and field), exit 2.
      {"8: 1e309 in a config",
       {"tx", circle, "--robot", "{d}/robot_1e309.json", "--port", "{pty}"},
       2,
       {"{d}/robot_1e309.json", "1e309", "mass_kg"},
       {"json.exception"}},
      {"8: a NOTE {\"summary\": 5}",
       {"replay", "{d}/summary5.glog"},
       2,
       {"{d}/summary5.glog", "summary"},
       {"json.exception"}},
      // A wrong-typed field of a NOTE names the NOTE, in the summary and in --json alike (it
      // was "header: unexpected value", exit 2, and --json exit 0).
      {"8: a NOTE {\"level\": 5}",
       {"replay", "{d}/level5.glog"},
       2,
       {"{d}/level5.glog", "NOTE record at byte", "level = 5 is not a string"},
       {"json.exception", "header"}},
      {"8: a NOTE {\"level\": 5}, --json",
       {"replay", "{d}/level5.glog", "--json"},
       2,
       {"{d}/level5.glog", "NOTE record at byte", "level = 5 is not a string"},
       {"json.exception", "header"}},
      {"8: a summary NOTE whose outcome is 5",
       {"replay", "{d}/outcome5.glog"},
       2,
       {"{d}/outcome5.glog", "summary.outcome = 5 is not a string"},
       {"json.exception", "header"}},
      // ---- 9: a timestamp >= 2^63 is a corrupt record.
      {"9: t_us = 2^63", {"replay", "{d}/t63.glog"}, 0, {"corrupt"}, {"9223372036854"}},
      // ---- 10: a bad log path is found before the port is touched (termios checked above).
      {"10: --log in /proc",
       {"tx", circle, "--port", "{pty}", "--log", "/proc/x.glog"},
       2,
       {"/proc/x.glog"}},
      // ---- 13: one number parser: NaN, infinities, hex, out of range refused, naming the option.
      {"13: --settle nan",
       {"tx", circle, "--port", "{pty}", "--settle", "nan"},
       2,
       {"--settle", "not a number"}},
      {"13: --reopen-for nan",
       {"tx", circle, "--port", "{pty}", "--reopen-for", "nan"},
       2,
       {"--reopen-for", "not a number"}},
      {"13: --lead inf",
       {"tx", circle, "--port", "{pty}", "--lead", "inf"},
       2,
       {"--lead", "not a number"}},
      {"13: --align nan",
       {"tx", circle, "--port", "{pty}", "--align", "nan"},
       2,
       {"--align", "not a number"}},
      {"13: --align 31 (beyond 30 s)",
       {"tx", circle, "--port", "{pty}", "--align", "31"},
       2,
       {"--align"}},
      {"13: emu --duration nan",
       {"emu", "--pty", "--duration", "nan"},
       2,
       {"--duration", "not a number"}},
      {"13: --seed -1", {"tx", circle, "--emulate", "--seed", "-1", "--no-log"}, 2, {"--seed"}},
      {"13: --seed 2^64",
       {"tx", circle, "--emulate", "--seed", "18446744073709551616", "--no-log"},
       2,
       {"--seed"}},
      {"13: --log ''", {"tx", circle, "--port", "{pty}", "--log", ""}, 2, {"--log"}},
      {"13: a duplicate JSON key",
       {"tx", circle, "--robot", "{d}/robot_dup.json", "--port", "{pty}"},
       2,
       {"{d}/robot_dup.json", "duplicate", "mass_kg"}},
      {"13: replay --speed 0x1",
       {"replay", "{d}/seed5.glog", "--to", "emulate", "--speed", "0x1", "--no-log"},
       2,
       {"--speed"}},
      {"13: --radius 0x10", {"traj", "circle", "--radius", "0x10"}, 2, {"--radius"}},
      {"13: --link-timeout nan",
       {"tx", circle, "--port", "{pty}", "--link-timeout", "nan"},
       2,
       {"--link-timeout"}},
      // ---- 14: messages and exit codes.
      {"14: emu --port /nonexistent",
       {"emu", "--port", "/nonexistent"},
       3,
       {"/nonexistent", "no such file"},
       {"directory"}},
      {"14: a directory as a config",
       {"tx", circle, "--robot", "{d}/adir", "--port", "{pty}"},
       2,
       {"{d}/adir: not a regular file (a directory)"}},
      {"14: a directory as a waypoint file",
       {"traj", "waypoints", "--file", "{d}/adir"},
       2,
       {"{d}/adir: not a regular file (a directory)"}},
      {"14: a port that is a regular file",
       {"tx", circle, "--port", "{d}/plain.txt"},
       2,
       {"{d}/plain.txt", "not a tty"}},
      {"14: a port that is a directory",
       {"tx", circle, "--port", "{d}/adir"},
       2,
       {"{d}/adir", "not a tty"}},
      {"14: /dev/null as a port", {"tx", circle, "--port", "/dev/null"}, 2, {"/dev/null"}},
      {"14: tcp://256.1.1.1", {"tx", circle, "--port", "tcp://256.1.1.1:5760"}, 2, {"256.1.1.1"}},
      {"14: traj --csv write error exits 1",
       {"traj", "circle", "--csv", "/dev/full"},
       1,
       {"/dev/full"}},
      {"14: replay --csv write error exits 1",
       {"replay", "{d}/seed5.glog", "--csv", "/dev/full"},
       1,
       {"/dev/full"}},
      // ---- 15: missing parent directories are not created (beyond the default runs/).
      {"15: --log in a missing directory",
       {"tx", circle, "--emulate", "--log", "{d}/nodir/sub/x.glog"},
       2,
       {"{d}/nodir/sub", "does not exist"}},
      {"15: --log-dir missing",
       {"tx", circle, "--emulate", "--log-dir", "{d}/nodir2/sub"},
       2,
       {"{d}/nodir2/sub", "does not exist"}},
      {"15: --truth-log in a missing directory",
       {"tx", circle, "--emulate", "--no-log", "--truth-log", "{d}/nodir3/t.glog"},
       2,
       {"{d}/nodir3", "does not exist"}},
      // ---- 2: the forged NOTE inside robot bytes never comes out as a note.
      {"2: forged NOTE inside an RX record with a damaged length",
       {"replay", "{d}/forged.glog", "--json"},
       0,
       {"genuine", "corrupt"},
       {"FORGED"}},
  };
  run_rows(rows, d, pty_);
  EXPECT_FALSE(std::filesystem::exists(d + "/nodir"));
  EXPECT_FALSE(std::filesystem::exists(d + "/nodir2"));
  EXPECT_FALSE(std::filesystem::exists(d + "/nodir3"));
  EXPECT_EQ(slurp(d + "/plain.txt"), "not a tty\n");
}

// 15: --csv, --svg and --plot replace a symlink (never write through it), atomically.
TEST_F(BadInputTable, OutputsReplaceSymlinksAndNeverFollowThem) {
  const std::string& d = dir_;
  write_file(d + "/victim.txt", "precious\n");
  for (const char* name : {"csv", "svg", "plot"}) {
    std::filesystem::create_symlink(d + "/victim.txt", d + "/" + name + ".link");
  }
  const std::vector<Row> rows = {
      {"15: traj --csv through a symlink",
       {"traj", "circle", "--csv", "{d}/csv.link", "--svg", "{d}/svg.link"},
       0,
       {}},
      {"15: tx to make a log",
       {"tx", "--traj=circle", "--emulate", "--log", "{d}/a.glog", "-q"},
       0,
       {}},
      {"15: replay --plot through a symlink",
       {"replay", "{d}/a.glog", "--plot", "{d}/plot.link"},
       0,
       {}},
  };
  run_rows(rows, d, pty_);
  EXPECT_EQ(slurp(d + "/victim.txt"), "precious\n");
  for (const char* name : {"csv", "svg", "plot"}) {
    const std::string p = d + "/" + name + ".link";
    EXPECT_FALSE(std::filesystem::is_symlink(p)) << p;
    EXPECT_TRUE(std::filesystem::is_regular_file(p)) << p;
    EXPECT_GT(std::filesystem::file_size(p), 100u) << p;
  }
  // No temporary file left behind.
  for (const auto& e : std::filesystem::directory_iterator(d)) {
    EXPECT_THAT(e.path().filename().string(), Not(HasSubstr(".tmp"))) << e.path();
  }
}

// 6: replay streams a log in bounded memory: a 200 MiB log (a valid header, then zeros, sparse
// on disk) is read with a peak RSS far below its size.
TEST_F(BadInputTable, ReplayOfAHugeLogNeedsBoundedMemory) {
  const std::string path = dir_ + "/huge.glog";
  {
    std::vector<std::uint8_t> head;
    runlog::append_header(head, {{"tool", "ground"}});
    runlog::append_record(head, runlog::RecordKind::kTx, 1000, std::vector<std::uint8_t>{0x00});
    write_bytes(path, head);
    ASSERT_EQ(::truncate(path.c_str(), 200 << 20), 0);
  }
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const int null = ::open("/dev/null", O_WRONLY);
    ::dup2(null, 1);
    ::dup2(null, 2);
    ::execl(ground_bin().c_str(), "ground", "replay", path.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  int status = 0;
  rusage ru{};
  ASSERT_EQ(::wait4(pid, &status, 0, &ru), pid);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  // ru_maxrss in KiB: the whole file would be 204800 KiB.
  EXPECT_LT(ru.ru_maxrss, 100 * 1024) << "peak RSS " << ru.ru_maxrss << " KiB";
}

// 16: a second TCP client of `ground emu --listen` is refused while one is connected, and the
// emulator says so; the first keeps its session.
TEST_F(BadInputTable, SecondTcpClientIsRefusedWhileOneIsConnected) {
  Process emu =
      Process::spawn({ground_bin(), "emu", "--listen", "tcp://127.0.0.1:0", "--duration", "30"},
                     dir_ + "/emu.out", dir_ + "/emu.err");
  ASSERT_TRUE(
      emu.wait_for_out([](const std::string& o) { return o.find('\n') != std::string::npos; }, 10s))
      << emu.err();
  const std::string where = emu.out().substr(0, emu.out().find('\n'));
  const auto colon = where.rfind(':');
  ASSERT_NE(colon, std::string::npos) << where;
  const int port = std::stoi(where.substr(colon + 1));
  auto connect_to = [&] {
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    EXPECT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    return fd;
  };
  // Readable with 0 bytes: the peer closed.
  auto closed_within = [](int fd, int ms) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, ms) <= 0) return false;
    char c;
    return ::recv(fd, &c, 1, MSG_PEEK | MSG_DONTWAIT) == 0;
  };
  const int first = connect_to();
  ASSERT_TRUE(emu.wait_for_err(
      [](const std::string& e) { return e.find("client connected") != std::string::npos; }, 10s))
      << emu.err();
  const int second = connect_to();
  EXPECT_TRUE(closed_within(second, 5000)) << "the second client was not refused";
  EXPECT_TRUE(emu.wait_for_err(
      [](const std::string& e) { return e.find("refused a second client") != std::string::npos; },
      5s))
      << emu.err();
  EXPECT_FALSE(closed_within(first, 300)) << "the first client lost its session";
  EXPECT_THAT(emu.err(), Not(HasSubstr("client gone")));
  ::close(second);
  ::close(first);
  EXPECT_TRUE(emu.wait_for_err(
      [](const std::string& e) { return e.find("client gone") != std::string::npos; }, 5s))
      << emu.err();
  emu.signal(SIGINT);
  const auto st = emu.wait_for(10s);
  ASSERT_TRUE(st.has_value());
  EXPECT_THAT(emu.err(), HasSubstr("1 client(s) (1 refused)"));
}

}  // namespace
}  // namespace ground::itest
