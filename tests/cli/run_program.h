// Runs a built program with an argument list (no shell) and collects its exit status, stdout
// and stderr, with a time limit.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>
#include <vector>

#include "test_support.h"

namespace posecast::testing {

struct ProgramResult {
  int status = -1;  // exit status; -1 when killed (e.g. by the time limit)
  std::string out, err;
  std::string FirstErrLine() const { return err.substr(0, err.find('\n')); }
};

inline std::filesystem::path Program(const std::string& name) {
  return BinaryDir() / (name == "posecast-view" ? "client" : "server") / name;
}

inline ProgramResult RunProgram(const std::string& name, const std::vector<std::string>& args,
                                int timeout_s = 60) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("posecast_cli_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string out_path = (dir / "out").string(), err_path = (dir / "err").string();
  const std::string binary = Program(name).string();
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int in = ::open("/dev/null", O_RDONLY);
    const int out = ::open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    const int err = ::open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    ::dup2(in, 0);
    ::dup2(out, 1);
    ::dup2(err, 2);
    std::vector<char*> argv = {const_cast<char*>(binary.c_str())};
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(binary.c_str(), argv.data());
    std::_Exit(127);
  }
  ProgramResult r;
  int raw = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(timeout_s);
  while (::waitpid(pid, &raw, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > deadline) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &raw, 0);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  auto read = [](const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  };
  r.out = read(out_path);
  r.err = read(err_path);
  std::filesystem::remove_all(dir);
  return r;
}

}  // namespace posecast::testing
