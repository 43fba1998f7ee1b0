// Writes a run log (format: include/ground/runlog.hpp, protocol/LOGFORMAT.md) to a file.
//
// The file is created exclusively: an existing file is never overwritten. Records are
// buffered and written with write(2) at least every flush_interval (default 100 ms) or when
// 64 KiB are buffered, so after a kill -9 everything older than that is in the file (the
// kernel holds it even though the process died); a record is only ever written whole by one
// write call, so a torn tail comes only from a crash of the machine or a full disk.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "ground/runlog.hpp"

namespace ground::io {

class RunLogWriter {
 public:
  // Creates the file (never its parent directory) and writes the header.
  // On failure returns nullptr and sets ec; why names the path and the reason.
  static std::unique_ptr<RunLogWriter> create(const std::string& path, const nlohmann::json& header,
                                              std::error_code& ec, std::string& why);
  // The two steps of create() apart, so that the file is proven creatable before a port is
  // opened and its header (which holds the port's clock) is written after.
  static std::unique_ptr<RunLogWriter> create_file(const std::string& path, std::error_code& ec,
                                                   std::string& why);
  // `--log -`: the log written to standard output (a pipe or a file, never a terminal:
  // refused, as binary on a terminal is useless). The writer takes a duplicate of fd 1, and fd 1
  // is then pointed at stderr, so that nothing printed afterwards (a summary, a stray message)
  // can land inside the binary stream; SIGPIPE is ignored, so a reader that goes away makes the
  // log's writes fail (error(), a warning and exit 5) instead of killing the run while the
  // robot moves. path() is then "stdout".
  static std::unique_ptr<RunLogWriter> create_stdout(std::error_code& ec, std::string& why);
  bool write_header(const nlohmann::json& header, std::error_code& ec, std::string& why);
  // Closes and removes a file created by create_file() (the port could not be opened); on
  // stdout it only closes it (the reader sees a log without header: nothing).
  void discard();
  ~RunLogWriter();

  // Appends one record; flushes when the buffer is older than the flush interval. After a
  // write error (error() set) records are dropped: the file ends at last_whole_t_us().
  void record(runlog::RecordKind kind, std::uint64_t t_us, std::span<const std::uint8_t> payload);
  void note(std::uint64_t t_us, const nlohmann::json& note);
  // Writes everything buffered. Returns false (and remembers the error) on a write failure.
  bool flush();
  // Flushes if the oldest buffered record is older than the flush interval.
  void flush_if_due();
  // Flush, fsync and close. Idempotent.
  void close();

  const std::string& path() const { return path_; }
  bool to_stdout() const { return to_stdout_; }
  std::error_code error() const { return error_; }
  std::uint64_t bytes_written() const { return written_; }
  // The time of the last record written whole, and how many were (after the header).
  std::optional<std::uint64_t> last_whole_t_us() const { return last_whole_t_us_; }
  std::uint64_t records_written() const { return records_; }
  std::chrono::milliseconds flush_interval{100};

 private:
  RunLogWriter(int fd, std::string path);

  int fd_ = -1;
  std::string path_;
  bool to_stdout_ = false;
  std::vector<std::uint8_t> buf_;
  std::chrono::steady_clock::time_point oldest_{};
  std::error_code error_;
  std::uint64_t written_ = 0;
  std::vector<std::pair<std::size_t, std::uint64_t>> marks_;  // buffered records: end, t_us
  std::optional<std::uint64_t> last_whole_t_us_;
  std::uint64_t records_ = 0;
};

// runs/<UTC time>-<traj>.glog, e.g. runs/2026-12-12T10-00-00Z-circle.glog.
std::string default_log_path(const std::string& dir, const std::string& traj_name);

}  // namespace ground::io
