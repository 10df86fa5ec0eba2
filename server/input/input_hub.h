// Owns the device sources, finds the device each slot wants (polling enumeration, so unplug /
// replug is picked up without a restart), and runs one reading thread per open device. The
// consumer (the daemon's tick) calls Latest(): a copy of the newest state under a per-slot
// mutex held only for that copy — it never waits on a device and never allocates.
//
// A device that vanishes (read error) is logged and its slot shows disconnected until it, or
// another matching device, appears again. A device that sends only garbage (max_bad_reports
// undecodable reports in a row) or whose descriptor does not parse is logged, closed and
// ignored for retry_after_ms before it is tried again.
#pragma once

#include <atomic>
#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "server/input/device_source.h"
#include "server/input/pad_mapping.h"

namespace posecast::input {

struct HubOptions {
  int scan_interval_ms = 500;
  int read_timeout_ms = 50;
  int max_bad_reports = 32;
  int retry_after_ms = 2000;
  const PadMappingSet* mappings = nullptr;    // not owned; nullptr = no standard pad mapping
  std::function<void(std::string_view)> log;  // nullptr = stderr
};

// Raw decoded values, for bindings on device usages rather than the standard pad.
struct RawControl {
  char name[32] = {};
  int64_t raw = 0;
  float axis = 0.0f;  // normalised when the control is an axis
  bool is_axis = false;
};
constexpr size_t kMaxRawControls = 48;

struct PadSnapshot {
  bool connected = false;
  uint64_t generation = 0;     // +1 on every (re)connect
  uint64_t reports = 0;        // reports applied in this connection
  int64_t last_report_ns = 0;  // steady_clock, 0 before the first report
  uint16_t vendor_id = 0;
  uint16_t product_id = 0;
  PadState pad;
  std::array<RawControl, kMaxRawControls> raw{};
  size_t raw_count = 0;
  std::array<int8_t, 4> hats{-1, -1, -1, -1};  // first hats, -1 = null
  uint32_t raw_buttons_lo = 0;                 // button numbers 1..32 pressed (bit n-1)

  const RawControl* FindRaw(std::string_view name) const;
};

class InputHub {
 public:
  InputHub(std::vector<std::unique_ptr<DeviceSource>> sources, HubOptions options);
  ~InputHub();
  InputHub(const InputHub&) = delete;
  InputHub& operator=(const InputHub&) = delete;

  // Slots are added before Start(); returns the slot index.
  int AddSlot(DeviceSelector selector);
  void Start();
  void Stop();

  // Non-blocking copy of the slot's newest state; false for an unknown slot.
  bool Latest(int slot, PadSnapshot& out) const;
  // Path of the device the slot is connected to ("" when none).
  std::string SlotDevice(int slot) const;
  // The devices seen by the last scan.
  std::vector<DeviceInfo> Devices() const;

 private:
  struct Slot;
  void ScanLoop();
  void ScanOnce();
  void ReadLoop(Slot* slot, std::unique_ptr<DeviceConnection> connection, DeviceInfo device);
  void Log(const std::string& message) const;

  std::vector<std::unique_ptr<DeviceSource>> sources_;
  HubOptions options_;
  std::vector<std::unique_ptr<Slot>> slots_;
  mutable std::mutex devices_mutex_;
  std::vector<DeviceInfo> devices_;
  std::mutex scan_mutex_;
  std::condition_variable scan_wake_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> rescan_{false};          // a reader ended: scan now rather than at the interval
  std::map<std::string, int64_t> retry_at_;  // scanner thread only: misbehaving devices
  std::thread scanner_;
  bool started_ = false;
};

}  // namespace posecast::input
