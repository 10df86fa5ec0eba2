// Input-to-wire latency of live puppeteering: a report is read by the InputHub's reader thread
// (PadSnapshot::last_report_ns, after the read and decode), the next tick applies the binding
// (button -> `speed` on the default character), evaluates, encodes, and the frame carrying the
// effect is taken from the subscriber's outbox by the writer thread (the moment a session would
// write it to its socket). Reports arrive at random phases of the tick, from a fake device on the
// real hub, with the real engine ticking at 60 Hz on a steady clock. Prints percentiles; not
// asserted. Target: p99 <= one tick + 1 ms (17.7 ms at 60 Hz).
//   build-x/tests/bench/input_latency_bench [--reports N]
#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <mutex>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "server/daemon/config.h"
#include "server/daemon/engine.h"
#include "server/daemon/puppet.h"
#include "server/input/fake_source.h"
#include "server/input/input_hub.h"
#include "server/input/recordings.h"

using namespace posecast;

namespace {

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::vector<uint8_t> Descriptor() {
  // The Xbox Series X|S Bluetooth descriptor: 17-byte reports, button 11 in byte 15 bit 2.
  std::ifstream in(std::string(POSECAST_SHARED_DIR) + "/hid/xbox_series_bt_0b13.desc.hex");
  std::vector<uint8_t> out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream tokens(line);
    std::string t;
    while (tokens >> t) out.push_back(static_cast<uint8_t>(std::stoul(t, nullptr, 16)));
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  int reports = 600;
  for (int i = 1; i + 1 < argc; ++i) {
    if (std::strcmp(argv[i], "--reports") == 0) reports = std::max(10, std::atoi(argv[i + 1]));
  }
  const std::vector<uint8_t> descriptor = Descriptor();
  if (descriptor.empty()) {
    std::fprintf(stderr, "input_latency_bench: needs %s/hid (POSECAST_SHARED_DIR)\n",
                 POSECAST_SHARED_DIR);
    return 2;
  }
  daemon::SteadyClock clock;
  daemon::LogRing log(stderr);
  daemon::EngineOptions options;
  options.tick_rate_hz = 60;
  options.workers = 0;
  daemon::Engine engine(clock, options, &log);
  std::string error;
  std::vector<std::string> problems;
  if (!engine.AddRig({"default", "default"}, &error) ||
      !engine.AddGraph({"default", "default", "default"}, &problems)) {
    std::fprintf(stderr, "input_latency_bench: %s\n", error.c_str());
    return 1;
  }
  const daemon::ConfigResult parsed = daemon::ParseConfig(R"(
[[entities]]
id = "demo"
[[entities.bindings]]
button = "button.11"
param = "speed"
pressed = 6.0
)",
                                                          "bench.toml", ".");
  if (!parsed.config) return 1;
  const daemon::DaemonConfig& config = *parsed.config;
  if (engine.CreateEntity(config.entities[0], 0, &error) == 0) {
    std::fprintf(stderr, "input_latency_bench: %s\n", error.c_str());
    return 1;
  }

  auto fake = std::make_unique<input::FakeDeviceSource>();
  input::FakeDeviceSource* device = fake.get();
  input::DeviceInfo info;
  info.path = "fake:xbox";
  info.vendor_id = 0x045e;
  info.product_id = 0x0b13;
  info.backend = "fake";
  device->Plug(info, descriptor);
  std::vector<std::unique_ptr<input::DeviceSource>> sources;
  sources.push_back(std::move(fake));
  input::HubOptions hub_options;
  hub_options.scan_interval_ms = 50;
  hub_options.log = [](std::string_view) {};
  input::InputHub hub(std::move(sources), hub_options);
  daemon::PuppetOptions puppet_options;
  puppet_options.label = "bench.toml";
  std::unique_ptr<daemon::Puppet> puppet =
      daemon::Puppet::Create(config, engine, &hub, puppet_options, &problems);
  if (puppet == nullptr) {
    for (const auto& p : problems) std::fprintf(stderr, "%s\n", p.c_str());
    return 1;
  }
  daemon::Puppet* pp = puppet.get();
  engine.set_input_hook([pp](int64_t tick, int advance) { pp->OnInput(tick, advance); });

  // Writer side: wakes on frames, takes them from the outbox like a session does.
  auto outbox = std::make_shared<daemon::Outbox>(8, 1024);
  daemon::Command subscribe;
  subscribe.kind = daemon::Command::Kind::kSubscribe;
  subscribe.session_id = 1;
  subscribe.outbox = outbox;
  subscribe.encoding = protocol::Encoding::kCompact;
  engine.Push(subscribe);
  std::mutex mutex;
  std::condition_variable wake;
  uint64_t frames_ready = 0;
  std::atomic<int64_t> effect_report_ns{0};  // set by the tick that applied a new report
  uint64_t seen_reports = 0;
  engine.set_on_frames([&] {
    const daemon::Puppet::Applied a = pp->last_applied();
    if (a.tick == static_cast<int64_t>(engine.current_tick()) && a.reports != seen_reports) {
      seen_reports = a.reports;
      effect_report_ns.store(a.report_ns, std::memory_order_release);
    }
    std::lock_guard lock(mutex);
    ++frames_ready;
    wake.notify_one();
  });
  std::vector<double> latencies_ms;
  latencies_ms.reserve(static_cast<size_t>(reports));
  std::atomic<bool> stop{false};
  std::thread writer([&] {
    uint64_t taken = 0;
    while (!stop.load()) {
      std::unique_lock lock(mutex);
      wake.wait_for(lock, std::chrono::milliseconds(50), [&] { return frames_ready != taken; });
      taken = frames_ready;
      lock.unlock();
      while (daemon::Outbox::Slot* slot = outbox->TakeOldest()) {
        const int64_t report_ns = effect_report_ns.exchange(0, std::memory_order_acq_rel);
        if (report_ns != 0) latencies_ms.push_back(static_cast<double>(NowNs() - report_ns) * 1e-6);
        outbox->Release(slot);
      }
    }
  });

  hub.Start();
  std::thread ticker([&] { engine.Run(stop, 0); });
  while (!device->IsOpen(info.path)) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  // Reports toggling button 11 at random times (35..65 ms apart: random tick phases).
  std::mt19937 rng(9);
  std::uniform_int_distribution<int> gap_us(35'000, 65'000);
  // A real report of the recording (xbox_series_bt_0b13.hidrecord), report ID first.
  std::vector<uint8_t> report = {0x01, 0xeb, 0x7e, 0x5f, 0x80, 0xeb, 0x7f, 0x85, 0x80,
                                 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00};
  for (int i = 0; i < reports; ++i) {
    std::this_thread::sleep_for(std::chrono::microseconds(gap_us(rng)));
    report[15] = (i % 2 == 0) ? 0x04 : 0x00;  // byte 15 bit 2 = button 11
    device->Send(info.path, report);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  stop = true;
  ticker.join();
  wake.notify_all();
  writer.join();
  hub.Stop();

  std::sort(latencies_ms.begin(), latencies_ms.end());
  if (latencies_ms.empty()) {
    std::fprintf(stderr, "input_latency_bench: no effect was measured\n");
    return 1;
  }
  auto pct = [&](double p) {
    return latencies_ms[std::min(
        latencies_ms.size() - 1,
        static_cast<size_t>(p * static_cast<double>(latencies_ms.size())))];
  };
  std::printf(
      "input-to-wire latency over %zu reports (60 Hz, tick = 16.67 ms): p50 %.2f ms, "
      "p90 %.2f ms, p99 %.2f ms, max %.2f ms; target p99 <= 17.67 ms; %llu ticks "
      "skipped\n",
      latencies_ms.size(), pct(0.5), pct(0.9), pct(0.99), latencies_ms.back(),
      static_cast<unsigned long long>(engine.skipped_ticks()));
  return 0;
}
