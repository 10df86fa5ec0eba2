// VMC-in to wire latency. A performer socket on 127.0.0.1 sends plain /VMC/Ext/Bone/Pos
// messages (Head turning one way, then the other) at random phases of the tick; the VMC receiver
// thread stamps each datagram when it has read it; the next tick applies it as the head's
// override, evaluates and encodes; measured to the moment the frame carrying the effect is taken
// from a subscriber's outbox by the writer thread (where a session writes it to its socket), and
// to the moment the same entity's VMC-out datagrams carrying it were handed to the kernel. The
// real engine at 60 Hz on the steady clock, the daemon's own VMC glue (VmcLive). Also prints the
// VMC-out bytes and datagrams per tick of the default character. Prints percentiles; asserts
// nothing.
//   build/tests/bench/vmc_latency_bench [--messages N]
#include <lo/lo.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "server/daemon/config.h"
#include "server/daemon/engine.h"
#include "server/daemon/vmc_live.h"
#include "server/vmc/vmc_link.h"

using namespace posecast;

namespace {

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::vector<uint8_t> HeadMessage(float yaw) {
  lo_message m = lo_message_new();
  lo_message_add(m, "sfffffff", "Head", 0.0f, 0.0f, 0.0f, 0.0f, std::sin(yaw / 2), 0.0f,
                 std::cos(yaw / 2));
  size_t size = 0;
  void* bytes = lo_message_serialise(m, "/VMC/Ext/Bone/Pos", nullptr, &size);
  std::vector<uint8_t> d(static_cast<uint8_t*>(bytes), static_cast<uint8_t*>(bytes) + size);
  free(bytes);
  lo_message_free(m);
  return d;
}

void Report(const char* what, std::vector<double> ms) {
  std::sort(ms.begin(), ms.end());
  if (ms.empty()) {
    std::printf("%s: nothing measured\n", what);
    return;
  }
  auto pct = [&](double p) {
    return ms[std::min(ms.size() - 1, static_cast<size_t>(p * static_cast<double>(ms.size())))];
  };
  std::printf("%s over %zu messages: p50 %.2f ms, p90 %.2f ms, p99 %.2f ms, max %.2f ms\n", what,
              ms.size(), pct(0.5), pct(0.9), pct(0.99), ms.back());
}

}  // namespace

int main(int argc, char** argv) {
  int messages = 300;
  for (int i = 1; i + 1 < argc; ++i) {
    if (std::strcmp(argv[i], "--messages") == 0) messages = std::max(10, std::atoi(argv[i + 1]));
  }
  daemon::SteadyClock clock;
  daemon::LogRing log(stderr);
  daemon::EngineOptions options;
  options.tick_rate_hz = 60;
  daemon::Engine engine(clock, options, &log);
  std::string error;
  std::vector<std::string> problems;
  if (!engine.AddRig({"default", "default"}, &error) ||
      !engine.AddGraph({"default", "default", "default"}, &problems)) {
    std::fprintf(stderr, "vmc_latency_bench: %s\n", error.c_str());
    return 1;
  }
  // VMC out goes to a socket of ours, drained by a thread (an avatar app's part).
  auto sink_socket = vmc::UdpSocket::Bind("127.0.0.1", 0, &error);
  if (sink_socket == nullptr) return 1;
  const daemon::ConfigResult parsed = daemon::ParseConfig(
      "[[entities]]\nid = \"demo\"\nvmc = { in = \"127.0.0.1:0\", out = \"127.0.0.1:" +
          std::to_string(sink_socket->local_port()) + "\" }\n",
      "bench.toml", ".");
  if (!parsed.config || engine.CreateEntity(parsed.config->entities[0], 0, &error) == 0) {
    std::fprintf(stderr, "vmc_latency_bench: %s\n", error.c_str());
    return 1;
  }
  engine.RunTick(0, 1);  // the creation
  std::unique_ptr<daemon::VmcLive> live =
      daemon::VmcLive::Open(*parsed.config, "bench.toml", engine, nullptr, log, &problems);
  if (live == nullptr) {
    for (const auto& p : problems) std::fprintf(stderr, "%s\n", p.c_str());
    return 1;
  }
  std::mutex mutex;
  std::vector<double> to_vmc_out_ms;
  std::atomic<uint64_t> out_frames{0}, out_bytes{0};
  int64_t last_input_ns = 0;  // sender thread only
  live->set_on_sent([&](const vmc::PerformerFrame& frame, size_t bytes) {
    const int64_t now = NowNs();
    out_frames.fetch_add(1);
    out_bytes.fetch_add(bytes);
    // The first frame sent with a newer input (a frame replaced before it was sent passes its
    // input on to the next one, so late sends are measured too).
    if (frame.input_ns != 0 && frame.input_ns != last_input_ns) {
      last_input_ns = frame.input_ns;
      std::lock_guard lock(mutex);
      to_vmc_out_ms.push_back(static_cast<double>(now - frame.input_ns) * 1e-6);
    }
  });
  daemon::VmcLive* lp = live.get();
  engine.set_input_hook([lp](int64_t tick, int advance) { lp->OnInput(tick, advance); });
  engine.set_evaluated_hook([lp](int64_t tick, int advance) { lp->OnEvaluated(tick, advance); });
  live->Start();

  // Writer side: wakes on frames, takes them from the outbox like a session does.
  auto outbox = std::make_shared<daemon::Outbox>(8, 1024);
  daemon::Command subscribe;
  subscribe.kind = daemon::Command::Kind::kSubscribe;
  subscribe.session_id = 1;
  subscribe.outbox = outbox;
  subscribe.encoding = protocol::Encoding::kCompact;
  engine.Push(subscribe);
  std::condition_variable wake;
  uint64_t frames_ready = 0, seen = 0;
  std::atomic<int64_t> effect_ns{0};
  engine.set_on_frames([&] {
    const daemon::VmcLive::Applied a = lp->last_applied();
    if (a.tick == static_cast<int64_t>(engine.current_tick()) && a.count != seen) {
      seen = a.count;
      effect_ns.store(a.receive_ns, std::memory_order_release);
    }
    std::lock_guard lock(mutex);
    ++frames_ready;
    wake.notify_one();
  });
  std::vector<double> to_wire_ms;
  std::atomic<bool> stop{false};
  std::thread writer([&] {
    uint64_t taken = 0;
    while (!stop.load()) {
      std::unique_lock lock(mutex);
      wake.wait_for(lock, std::chrono::milliseconds(50), [&] { return frames_ready != taken; });
      taken = frames_ready;
      lock.unlock();
      while (daemon::Outbox::Slot* slot = outbox->TakeOldest()) {
        const int64_t received = effect_ns.exchange(0, std::memory_order_acq_rel);
        if (received != 0) to_wire_ms.push_back(static_cast<double>(NowNs() - received) * 1e-6);
        outbox->Release(slot);
      }
    }
  });
  std::thread drain([&] {
    std::vector<uint8_t> buffer(65536);
    vmc::SourceAddress from;
    while (!stop.load()) sink_socket->Receive(buffer, &from, 50);
  });
  std::thread ticker([&] { engine.Run(stop, 0); });

  auto performer = vmc::UdpSocket::Connect("127.0.0.1", live->input_ports().at(0), &error);
  if (performer == nullptr) return 1;
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  std::mt19937 rng(19);
  std::uniform_int_distribution<int> gap_us(35'000, 65'000);
  for (int i = 0; i < messages; ++i) {
    std::this_thread::sleep_for(std::chrono::microseconds(gap_us(rng)));
    performer->Send(HeadMessage(i % 2 == 0 ? 1.2f : -1.2f));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  stop = true;
  ticker.join();
  wake.notify_all();
  writer.join();
  drain.join();
  live->Stop();

  Report("VMC-in to wire (datagram read -> frame with its effect taken by the writer)", to_wire_ms);
  Report("VMC-in to VMC-out (datagram read -> VMC datagrams with its effect sent)", to_vmc_out_ms);
  const uint64_t frames = out_frames.load();
  if (frames > 0) {
    std::printf(
        "VMC out, default character: %.0f bytes per tick (%llu frames sent, %llu ticks "
        "skipped)\n",
        static_cast<double>(out_bytes.load()) / static_cast<double>(frames),
        static_cast<unsigned long long>(frames),
        static_cast<unsigned long long>(engine.skipped_ticks()));
  }
  return 0;
}
