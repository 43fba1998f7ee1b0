// A child process for the integration tests: the real `ground` binary (or python3) spawned with
// posix_spawn, stdout and stderr captured to files, stdin from /dev/null.
//
// Nothing here can hang a test: every wait has a deadline, and the destructor of a Process
// whose child still runs kills it (SIGKILL) and reaps it.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "support.hpp"

namespace ground::itest {

using namespace std::chrono_literals;

// How a child ended.
struct ExitStatus {
  bool exited = false;      // exit() was called: code is valid
  int code = -1;            // exit code
  int signal = 0;           // the terminating signal, when !exited
  std::string str() const;  // "exit 3", "signal 9"
};

// How to start a child beyond its argv: the file to execute when it is not argv[0] (so a
// test can give the child the argv[0] a user's shell would, "ground"), and the directory it
// starts in ("" = the test's).
struct SpawnOptions {
  std::string exe;
  std::string cwd;
};

class Process {
 public:
  // Spawns argv[0] (a path) with argv; stdout and stderr go to out_path and err_path
  // (truncated). Fails the calling test (ADD_FAILURE) and returns a process that is not
  // running when the spawn fails.
  static Process spawn(const std::vector<std::string>& argv, const std::string& out_path,
                       const std::string& err_path, const SpawnOptions& options = {});

  Process() = default;
  Process(Process&& o) noexcept;
  Process& operator=(Process&& o) noexcept;
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;
  ~Process();  // SIGKILL and reap a child that still runs

  pid_t pid() const { return pid_; }
  bool valid() const { return pid_ > 0; }
  // The child has not been reaped yet (it may be a zombie until the next poll).
  bool running();

  // Waits up to timeout for the child to end; nullopt when it still runs then.
  std::optional<ExitStatus> wait_for(std::chrono::milliseconds timeout);
  // The status once reaped.
  const std::optional<ExitStatus>& status() const { return status_; }

  void signal(int sig);
  // SIGKILL and reap (bounded wait).
  void kill9();

  std::string out() const;  // the captured stdout so far
  std::string err() const;  // the captured stderr so far
  const std::string& out_path() const { return out_path_; }
  const std::string& err_path() const { return err_path_; }

  // Polls stdout every 5 ms until pred(stdout) holds, the child ended, or timeout.
  bool wait_for_out(const std::function<bool(const std::string&)>& pred,
                    std::chrono::milliseconds timeout);
  // Same for stderr.
  bool wait_for_err(const std::function<bool(const std::string&)>& pred,
                    std::chrono::milliseconds timeout);

 private:
  bool poll();  // reaps with WNOHANG; true when reaped (now or before)

  pid_t pid_ = -1;
  std::optional<ExitStatus> status_;
  std::string out_path_, err_path_;
};

// Runs argv to completion (at most timeout, then SIGKILL) and returns its status; output as
// for Process::spawn.
struct RunOutput {
  ExitStatus status;
  bool timed_out = false;
  std::string out, err;
};
RunOutput run(const std::vector<std::string>& argv, const std::string& out_path,
              const std::string& err_path, std::chrono::milliseconds timeout,
              const SpawnOptions& options = {});

// A fresh, empty directory for one test (under the current directory, named after the running
// gtest test, so tests run in parallel by ctest do not share files). Returns its path.
std::string test_dir();

using ground::test::slurp;
using ground::test::write_file;

}  // namespace ground::itest
