#include "process.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

extern char** environ;

namespace ground::itest {

std::string ExitStatus::str() const {
  return exited ? "exit " + std::to_string(code) : "signal " + std::to_string(signal);
}

Process Process::spawn(const std::vector<std::string>& argv, const std::string& out_path,
                       const std::string& err_path, const SpawnOptions& options) {
  Process p;
  p.out_path_ = out_path;
  p.err_path_ = err_path;
  std::vector<char*> cargv;
  for (const std::string& a : argv) cargv.push_back(const_cast<char*>(a.c_str()));
  cargv.push_back(nullptr);

  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, out_path.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&fa, STDERR_FILENO, err_path.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (!options.cwd.empty()) posix_spawn_file_actions_addchdir_np(&fa, options.cwd.c_str());
  // The child starts with default signal dispositions and an empty mask, whatever the test
  // runner set (a SIGINT ignored by the parent must still reach ground's handler).
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  sigset_t none, all;
  sigemptyset(&none);
  sigfillset(&all);
  posix_spawnattr_setsigmask(&attr, &none);
  posix_spawnattr_setsigdefault(&attr, &all);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);

  pid_t pid = -1;
  const int rc = ::posix_spawn(&pid, options.exe.empty() ? cargv[0] : options.exe.c_str(), &fa,
                               &attr, cargv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  posix_spawnattr_destroy(&attr);
  if (rc != 0) {
    ADD_FAILURE() << "posix_spawn " << argv[0] << ": " << std::strerror(rc);
    return p;
  }
  p.pid_ = pid;
  return p;
}

Process::Process(Process&& o) noexcept
    : pid_(std::exchange(o.pid_, -1)),
      status_(std::move(o.status_)),
      out_path_(std::move(o.out_path_)),
      err_path_(std::move(o.err_path_)) {}

Process& Process::operator=(Process&& o) noexcept {
  if (this != &o) {
    if (valid() && !status_) kill9();
    pid_ = std::exchange(o.pid_, -1);
    status_ = std::move(o.status_);
    out_path_ = std::move(o.out_path_);
    err_path_ = std::move(o.err_path_);
  }
  return *this;
}

Process::~Process() {
  if (valid() && !status_) kill9();
}

bool Process::poll() {
  if (status_) return true;
  if (!valid()) return true;
  int st = 0;
  const pid_t r = ::waitpid(pid_, &st, WNOHANG);
  if (r == 0) return false;
  ExitStatus s;
  if (r == pid_) {
    if (WIFEXITED(st)) {
      s.exited = true;
      s.code = WEXITSTATUS(st);
    } else if (WIFSIGNALED(st)) {
      s.signal = WTERMSIG(st);
    }
  }
  status_ = s;
  return true;
}

bool Process::running() {
  return valid() && !poll();
}

std::optional<ExitStatus> Process::wait_for(std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (!poll()) {
    if (std::chrono::steady_clock::now() >= end) return std::nullopt;
    std::this_thread::sleep_for(2ms);
  }
  return status_;
}

void Process::signal(int sig) {
  if (valid() && !poll()) ::kill(pid_, sig);
}

void Process::kill9() {
  if (!valid() || poll()) return;
  ::kill(pid_, SIGKILL);
  // SIGKILL cannot be caught; the kernel reaps quickly. Bounded anyway.
  if (!wait_for(5000ms)) ADD_FAILURE() << "pid " << pid_ << " survived SIGKILL for 5 s";
}

std::string Process::out() const {
  return slurp(out_path_);
}
std::string Process::err() const {
  return slurp(err_path_);
}

bool Process::wait_for_out(const std::function<bool(const std::string&)>& pred,
                           std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    if (pred(out())) return true;
    if (poll()) return pred(out());
    if (std::chrono::steady_clock::now() >= end) return false;
    std::this_thread::sleep_for(5ms);
  }
}

bool Process::wait_for_err(const std::function<bool(const std::string&)>& pred,
                           std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    if (pred(err())) return true;
    if (poll()) return pred(err());
    if (std::chrono::steady_clock::now() >= end) return false;
    std::this_thread::sleep_for(5ms);
  }
}

RunOutput run(const std::vector<std::string>& argv, const std::string& out_path,
              const std::string& err_path, std::chrono::milliseconds timeout,
              const SpawnOptions& options) {
  Process p = Process::spawn(argv, out_path, err_path, options);
  RunOutput r;
  if (const auto st = p.wait_for(timeout)) {
    r.status = *st;
  } else {
    r.timed_out = true;
    p.kill9();
    if (p.status()) r.status = *p.status();
  }
  r.out = p.out();
  r.err = p.err();
  return r;
}

std::string test_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = info ? std::string(info->test_suite_name()) + "." + info->name() : "no_test";
  for (char& c : name) {
    if (c == '/') c = '_';
  }
  const std::filesystem::path dir = std::filesystem::absolute("work") / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

}  // namespace ground::itest
