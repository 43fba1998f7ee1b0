#include "ground/io/runlog_writer.hpp"

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>

#include <fcntl.h>
#include <unistd.h>

#include <fmt/core.h>

namespace ground::io {

std::unique_ptr<RunLogWriter> RunLogWriter::create(const std::string& path,
                                                   const nlohmann::json& header,
                                                   std::error_code& ec, std::string& why) {
  std::unique_ptr<RunLogWriter> w = create_file(path, ec, why);
  if (w && !w->write_header(header, ec, why)) w.reset();
  return w;
}

std::unique_ptr<RunLogWriter> RunLogWriter::create_file(const std::string& path,
                                                        std::error_code& ec, std::string& why) {
  ec.clear();
  // The parent directory must exist: a typo in --log never creates directories (the CLI
  // creates the default runs/ itself).
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) {
    const int e = errno;
    ec = std::error_code(e, std::system_category());
    const std::filesystem::path parent = std::filesystem::path(path).parent_path();
    why = e == EEXIST
              ? fmt::format(
                    "log file {} already exists; it is never overwritten (choose another --log)",
                    path)
          : e == ENOENT && !parent.empty() && !std::filesystem::is_directory(parent)
              ? fmt::format("cannot create log file {}: directory {} does not exist", path,
                            parent.string())
              : fmt::format("cannot create log file {}: {}", path, std::strerror(e));
    return nullptr;
  }
  return std::unique_ptr<RunLogWriter>(new RunLogWriter(fd, path));
}

std::unique_ptr<RunLogWriter> RunLogWriter::create_stdout(std::error_code& ec, std::string& why) {
  ec.clear();
  std::fflush(stdout);
  if (::isatty(STDOUT_FILENO) == 1) {
    ec = std::make_error_code(std::errc::inappropriate_io_control_operation);
    why =
        "--log -: stdout is a terminal, and a run log is binary; pipe it (--log - | ground "
        "replay -) or redirect it to a file";
    return nullptr;
  }
  const int fd = ::fcntl(STDOUT_FILENO, F_DUPFD_CLOEXEC, 3);
  if (fd < 0 || ::dup2(STDERR_FILENO, STDOUT_FILENO) < 0) {
    const int e = errno;
    if (fd >= 0) ::close(fd);
    ec = std::error_code(e, std::system_category());
    why = fmt::format("--log -: cannot use stdout: {}", std::strerror(e));
    return nullptr;
  }
  std::signal(SIGPIPE, SIG_IGN);
  auto w = std::unique_ptr<RunLogWriter>(new RunLogWriter(fd, "stdout"));
  w->to_stdout_ = true;
  return w;
}

bool RunLogWriter::write_header(const nlohmann::json& header, std::error_code& ec,
                                std::string& why) {
  runlog::append_header(buf_, header);
  if (!flush()) {
    ec = error_;
    why = fmt::format("cannot write log file {}: {}", path_, ec.message());
    return false;
  }
  return true;
}

void RunLogWriter::discard() {
  if (fd_ < 0) return;
  ::close(fd_);
  fd_ = -1;
  if (!to_stdout_) ::unlink(path_.c_str());
}

RunLogWriter::RunLogWriter(int fd, std::string path) : fd_(fd), path_(std::move(path)) {}

RunLogWriter::~RunLogWriter() {
  close();
}

void RunLogWriter::record(runlog::RecordKind kind, std::uint64_t t_us,
                          std::span<const std::uint8_t> payload) {
  if (fd_ < 0) return;
  if (error_) return;  // the log stops at the first write error (last_whole_t_us())
  if (buf_.empty()) oldest_ = std::chrono::steady_clock::now();
  runlog::append_record(buf_, kind, t_us, payload);
  marks_.push_back({buf_.size(), t_us});
  if (buf_.size() >= (64u << 10)) {
    flush();
  } else {
    flush_if_due();
  }
}

void RunLogWriter::note(std::uint64_t t_us, const nlohmann::json& note) {
  const std::string text = note.dump();
  record(runlog::RecordKind::kNote, t_us,
         std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
}

bool RunLogWriter::flush() {
  if (fd_ < 0 || buf_.empty() || error_) {
    buf_.clear();
    marks_.clear();
    return !error_;
  }
  std::size_t off = 0;
  while (off < buf_.size()) {
    const ssize_t n = ::write(fd_, buf_.data() + off, buf_.size() - off);
    if (n < 0) {
      if (errno == EINTR) continue;
      error_ = std::error_code(errno, std::system_category());
      break;
    }
    off += static_cast<std::size_t>(n);
  }
  // The records written whole: the file is complete up to the last of them.
  for (const auto& [end, t] : marks_) {
    if (end > off) break;
    last_whole_t_us_ = t;
    ++records_;
  }
  written_ += off;
  buf_.clear();
  marks_.clear();
  return !error_;
}

void RunLogWriter::flush_if_due() {
  if (!buf_.empty() && std::chrono::steady_clock::now() - oldest_ >= flush_interval) flush();
}

void RunLogWriter::close() {
  if (fd_ < 0) return;
  flush();
  if (!to_stdout_) ::fsync(fd_);
  ::close(fd_);
  fd_ = -1;
}

std::string default_log_path(const std::string& dir, const std::string& traj_name) {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y-%m-%dT%H-%M-%SZ", &tm);
  std::string base = fmt::format("{}/{}-{}", dir, stamp, traj_name);
  // Two runs in the same second must not collide: add a counter.
  std::string path = base + ".glog";
  for (int i = 2; std::filesystem::exists(path); ++i) path = fmt::format("{}-{}.glog", base, i);
  return path;
}

}  // namespace ground::io
