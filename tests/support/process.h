// Programs under test as child processes: RunProgram (a command line to completion, its stdout,
// stderr and exit status, with a time limit) and DaemonProcess (a long-running posecastd whose
// stderr lines are read while it runs). Both fail the current test when the child's output holds
// a sanitizer report: a daemon is ended with SIGTERM and waited for, so LeakSanitizer runs and a
// late AddressSanitizer or UBSan report is read rather than lost with a SIGKILL.
#pragma once

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "test_support.h"

namespace posecast::testing {

inline std::string PosecastdBinary() { return (BinaryDir() / "server" / "posecastd").string(); }
inline std::string PosecastBinary() { return (BinaryDir() / "server" / "posecast").string(); }

// The first line of a sanitizer report in `output` ("" when there is none).
inline std::string SanitizerReport(std::string_view output) {
  static constexpr std::string_view kMarkers[] = {
      "ERROR: AddressSanitizer",  "ERROR: LeakSanitizer",
      "WARNING: ThreadSanitizer", "SUMMARY: UndefinedBehaviorSanitizer",
      "runtime error: ",          "ERROR: UndefinedBehaviorSanitizer"};
  size_t first = std::string_view::npos;
  for (std::string_view marker : kMarkers) first = std::min(first, output.find(marker));
  if (first == std::string_view::npos) return {};
  const size_t begin = output.rfind('\n', first);
  const size_t start = begin == std::string_view::npos ? 0 : begin + 1;
  return std::string(output.substr(start, output.find('\n', first) - start));
}

namespace detail {

// fork + execv of `binary` with stdout/stderr on the given descriptors (-1: /dev/null). Under a
// sanitizer build leak checking is switched on for the child even where the test itself runs
// without it (the GL tests): daemons and tools have no reason to leak.
inline pid_t Spawn(const std::string& binary, std::vector<std::string> args, int out_fd, int err_fd,
                   int close_fd_a, int close_fd_b) {
  std::string asan;
  if (const char* a = std::getenv("ASAN_OPTIONS")) asan = std::string(a) + ":detect_leaks=1";
  const pid_t pid = ::fork();
  if (pid != 0) return pid;
  const int null_fd = ::open("/dev/null", O_RDWR);
  ::dup2(null_fd, 0);
  ::dup2(out_fd >= 0 ? out_fd : null_fd, 1);
  ::dup2(err_fd >= 0 ? err_fd : null_fd, 2);
  for (int fd : {close_fd_a, close_fd_b, out_fd, err_fd, null_fd}) {
    if (fd > 2) ::close(fd);
  }
  if (!asan.empty()) ::setenv("ASAN_OPTIONS", asan.c_str(), 1);
  std::vector<char*> argv;
  argv.push_back(const_cast<char*>(binary.c_str()));
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  ::execv(binary.c_str(), argv.data());
  std::_Exit(127);
}

// Exit status, or -SIGNAL when the child was killed by a signal.
inline int DecodeStatus(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return -WTERMSIG(status);
  return -1000;
}

}  // namespace detail

struct ProgramResult {
  int status = -1000;  // exit status, -SIGNAL when killed, -1000 when it could not run
  bool timed_out = false;
  std::string out, err;
};

// Runs `binary args...` to completion (SIGKILL after timeout_ms, reported as timed_out); fails
// the current test on a sanitizer report in its stderr.
inline ProgramResult RunProgram(const std::string& binary, std::vector<std::string> args,
                                int timeout_ms = 60000) {
  ProgramResult r;
  int out[2], err[2];
  if (::pipe2(out, O_CLOEXEC) != 0) return r;
  if (::pipe2(err, O_CLOEXEC) != 0) {
    ::close(out[0]);
    ::close(out[1]);
    return r;
  }
  const pid_t pid = detail::Spawn(binary, std::move(args), out[1], err[1], out[0], err[0]);
  ::close(out[1]);
  ::close(err[1]);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  pollfd fds[2] = {{out[0], POLLIN, 0}, {err[0], POLLIN, 0}};
  std::string* sinks[2] = {&r.out, &r.err};
  int open = 2;
  while (open > 0) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                          deadline - std::chrono::steady_clock::now())
                          .count();
    if (left <= 0) {
      r.timed_out = true;
      ::kill(pid, SIGKILL);
      break;
    }
    if (::poll(fds, 2, static_cast<int>(std::min<int64_t>(left, 200))) < 0) continue;
    for (int i = 0; i < 2; ++i) {
      if (fds[i].fd < 0 || (fds[i].revents & (POLLIN | POLLHUP | POLLERR)) == 0) continue;
      char buffer[8192];
      const ssize_t n = ::read(fds[i].fd, buffer, sizeof buffer);
      if (n > 0) {
        sinks[i]->append(buffer, static_cast<size_t>(n));
      } else {
        ::close(fds[i].fd);
        fds[i].fd = -1;
        --open;
      }
    }
  }
  for (const pollfd& p : fds) {
    if (p.fd >= 0) ::close(p.fd);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  r.status = detail::DecodeStatus(status);
  const std::string report = SanitizerReport(r.err);
  if (!report.empty())
    ADD_FAILURE() << "sanitizer report from " << binary << ": " << report << "\n" << r.err;
  return r;
}

// The real posecastd as a subprocess (127.0.0.1 only), its stdout and stderr read line by line,
// so tests can wait for "listening on HOST:PORT", the controller token and any later log line.
// The destructor ends a running daemon with SIGTERM (SIGKILL and a test failure when it does not
// exit within a generous time) and fails the test on any sanitizer report in its output.
class DaemonProcess {
 public:
  explicit DaemonProcess(std::vector<std::string> args) : binary_(PosecastdBinary()) {
    int fds[2];
    if (::pipe2(fds, O_CLOEXEC) != 0) return;
    pid_ = detail::Spawn(binary_, std::move(args), fds[1], fds[1], fds[0], -1);
    ::close(fds[1]);
    fd_ = fds[0];
    reader_ = std::thread([this] { Read(); });
  }
  DaemonProcess(const DaemonProcess&) = delete;
  DaemonProcess& operator=(const DaemonProcess&) = delete;
  ~DaemonProcess() {
    if (pid_ > 0 && !exited_) {
      ::kill(pid_, SIGTERM);
      if (!WaitExit(GenerousMs(20000))) {
        ADD_FAILURE() << "posecastd did not exit within " << GenerousMs(20000) << " ms of SIGTERM\n"
                      << Log();
        ::kill(pid_, SIGKILL);
        WaitExit(-1);
      }
    }
    if (reader_.joinable()) reader_.join();
    if (fd_ >= 0) ::close(fd_);
    CheckSanitizers();
  }

  pid_t pid() const { return pid_; }

  // Waits for a line containing `needle`; returns the text after it ("" on timeout or exit).
  std::string WaitFor(const std::string& needle, int timeout_ms = GenerousMs(10000)) {
    std::unique_lock<std::mutex> lock(mutex_);
    std::string found;
    const bool ok = cv_.wait_for(lock, std::chrono::milliseconds(timeout_ms), [&] {
      for (const std::string& line : lines_) {
        const size_t at = line.find(needle);
        if (at != std::string::npos) {
          found = line.substr(at + needle.size());
          return true;
        }
      }
      return eof_;
    });
    return ok ? found : std::string();
  }
  // Waits for the count-th line containing `needle` (1-based); false on timeout or exit.
  bool WaitForCount(const std::string& needle, size_t count, int timeout_ms = GenerousMs(10000)) {
    std::unique_lock<std::mutex> lock(mutex_);
    return cv_.wait_for(lock, std::chrono::milliseconds(timeout_ms), [&] {
      return CountLocked(needle) >= count || eof_;
    }) && CountLocked(needle) >= count;
  }
  size_t Count(const std::string& needle) {
    std::lock_guard<std::mutex> lock(mutex_);
    return CountLocked(needle);
  }
  bool HasLine(const std::string& needle) { return Count(needle) > 0; }
  std::string Log() {
    std::lock_guard<std::mutex> lock(mutex_);
    std::string all;
    for (const std::string& l : lines_) all += l + "\n";
    return all;
  }
  // The port of the first "<what> HOST:PORT" line ("listening on", "metrics on http://",
  // "http on"): the daemon binds port 0 and says which port it got. 0 on failure.
  uint16_t PortAfter(const std::string& what) {
    const std::string rest = WaitFor(what);
    const size_t colon = rest.find(':', rest.rfind(']') == std::string::npos ? 0 : rest.rfind(']'));
    if (colon == std::string::npos) return 0;
    return static_cast<uint16_t>(std::atoi(rest.c_str() + colon + 1));
  }
  uint16_t Port() { return PortAfter("listening on "); }
  uint16_t MetricsPort() { return PortAfter("metrics on http://"); }
  uint16_t HttpPort() { return PortAfter("http on "); }
  std::string Token() { return WaitFor("controller token: "); }
  void Signal(int sig) {
    if (pid_ > 0 && !exited_) ::kill(pid_, sig);
  }
  // Exit status (-SIGNAL when killed by a signal); waits as long as it takes.
  int Wait() {
    WaitExit(-1);
    return status_;
  }
  // SIGTERM and wait: the clean shutdown a test asserts on.
  int Stop() {
    Signal(SIGTERM);
    return Wait();
  }
  // kill -9 and wait (crash tests): no shutdown code runs.
  void Kill() {
    Signal(SIGKILL);
    Wait();
  }
  bool exited() const { return exited_; }

 private:
  size_t CountLocked(const std::string& needle) const {
    size_t n = 0;
    for (const std::string& line : lines_) n += line.find(needle) != std::string::npos;
    return n;
  }
  // timeout_ms < 0: block. False when the child is still running at the timeout.
  bool WaitExit(int timeout_ms) {
    if (exited_ || pid_ <= 0) return true;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    int status = 0;
    while (true) {
      const pid_t got = ::waitpid(pid_, &status, timeout_ms < 0 ? 0 : WNOHANG);
      if (got == pid_) break;
      if (got < 0 && errno != EINTR) return false;
      if (timeout_ms >= 0 && std::chrono::steady_clock::now() >= deadline) return false;
      if (timeout_ms >= 0) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    exited_ = true;
    status_ = detail::DecodeStatus(status);
    return true;
  }
  void CheckSanitizers() {
    const std::string log = Log();
    const std::string report = SanitizerReport(log);
    if (!report.empty())
      ADD_FAILURE() << "sanitizer report from posecastd: " << report << "\n" << log;
  }
  void Read() {
    std::string partial;
    char buffer[4096];
    while (true) {
      const ssize_t n = ::read(fd_, buffer, sizeof(buffer));
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) break;
      partial.append(buffer, static_cast<size_t>(n));
      size_t nl;
      while ((nl = partial.find('\n')) != std::string::npos) {
        std::lock_guard<std::mutex> lock(mutex_);
        lines_.push_back(partial.substr(0, nl));
        partial.erase(0, nl + 1);
        cv_.notify_all();
      }
    }
    std::lock_guard<std::mutex> lock(mutex_);
    if (!partial.empty()) lines_.push_back(partial);
    eof_ = true;
    cv_.notify_all();
  }

  std::string binary_;
  pid_t pid_ = -1;
  int fd_ = -1;
  std::thread reader_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<std::string> lines_;
  bool eof_ = false;
  bool exited_ = false;
  int status_ = 0;
};

}  // namespace posecast::testing
