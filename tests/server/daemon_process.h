// Starts the real posecastd as a subprocess (127.0.0.1 only) and reads its stderr lines, so
// integration tests can wait for "listening on HOST:PORT" and the controller token.
#pragma once

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "test_support.h"

namespace posecast::testing {

class DaemonProcess {
 public:
  explicit DaemonProcess(std::vector<std::string> args) {
    const std::string binary = (BinaryDir() / "server" / "posecastd").string();
    int fds[2];
    if (::pipe(fds) != 0) return;
    pid_ = ::fork();
    if (pid_ == 0) {
      ::dup2(fds[1], 2);
      ::close(fds[0]);
      ::close(fds[1]);
      std::vector<char*> argv;
      argv.push_back(const_cast<char*>(binary.c_str()));
      for (std::string& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(binary.c_str(), argv.data());
      std::_Exit(127);
    }
    ::close(fds[1]);
    fd_ = fds[0];
    reader_ = std::thread([this] { Read(); });
  }
  ~DaemonProcess() {
    if (pid_ > 0 && !exited_) {
      ::kill(pid_, SIGKILL);
      Wait();
    }
    if (reader_.joinable()) reader_.join();
    if (fd_ >= 0) ::close(fd_);
  }

  // Waits for a line containing `needle`; returns the text after it ("" on timeout).
  std::string WaitFor(const std::string& needle, int timeout_ms = 10000) {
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
  bool HasLine(const std::string& needle) {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const std::string& line : lines_) {
      if (line.find(needle) != std::string::npos) return true;
    }
    return false;
  }
  std::string Log() {
    std::lock_guard<std::mutex> lock(mutex_);
    std::string all;
    for (const std::string& l : lines_) all += l + "\n";
    return all;
  }
  // Port from "listening on 127.0.0.1:PORT" (0 on failure).
  uint16_t Port() {
    const std::string rest = WaitFor("listening on 127.0.0.1:");
    return rest.empty() ? 0 : static_cast<uint16_t>(std::stoi(rest));
  }
  std::string Token() { return WaitFor("controller token: "); }
  void Signal(int sig) {
    if (pid_ > 0 && !exited_) ::kill(pid_, sig);
  }
  // Exit status (-1 when killed by a signal).
  int Wait() {
    if (exited_) return status_;
    int status = 0;
    ::waitpid(pid_, &status, 0);
    exited_ = true;
    status_ = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return status_;
  }

 private:
  void Read() {
    std::string partial;
    char buffer[4096];
    while (true) {
      const ssize_t n = ::read(fd_, buffer, sizeof(buffer));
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
    eof_ = true;
    cv_.notify_all();
  }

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
