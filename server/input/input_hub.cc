#include "server/input/input_hub.h"

#include <chrono>
#include <cstdio>
#include <cstring>
#include <map>

namespace posecast::input {
namespace {

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::string Describe(const DeviceInfo& d) {
  char ids[16];
  std::snprintf(ids, sizeof ids, "%04x:%04x", d.vendor_id, d.product_id);
  return d.path + " (" + ids + (d.product.empty() ? "" : " " + d.product) + ")";
}

}  // namespace

struct InputHub::Slot {
  DeviceSelector selector;
  mutable std::mutex state_mutex;
  PadSnapshot state;
  std::thread reader;
  std::atomic<bool> busy{false};  // a reader thread owns a device for this slot
  std::string device_path;        // guarded by state_mutex
  uint64_t generation = 0;
};

const RawControl* PadSnapshot::FindRaw(std::string_view name) const {
  for (size_t i = 0; i < raw_count; ++i) {
    if (name == raw[i].name) return &raw[i];
  }
  return nullptr;
}

InputHub::InputHub(std::vector<std::unique_ptr<DeviceSource>> sources, HubOptions options)
    : sources_(std::move(sources)), options_(std::move(options)) {}

InputHub::~InputHub() { Stop(); }

int InputHub::AddSlot(DeviceSelector selector) {
  auto slot = std::make_unique<Slot>();
  slot->selector = std::move(selector);
  slots_.push_back(std::move(slot));
  return static_cast<int>(slots_.size()) - 1;
}

void InputHub::Start() {
  if (started_) return;
  started_ = true;
  stop_ = false;
  scanner_ = std::thread([this] { ScanLoop(); });
}

void InputHub::Stop() {
  if (!started_) return;
  stop_ = true;
  scan_wake_.notify_all();
  if (scanner_.joinable()) scanner_.join();
  for (auto& slot : slots_) {
    if (slot->reader.joinable()) slot->reader.join();
  }
  started_ = false;
}

bool InputHub::Latest(int slot, PadSnapshot& out) const {
  if (slot < 0 || static_cast<size_t>(slot) >= slots_.size()) return false;
  const Slot& s = *slots_[static_cast<size_t>(slot)];
  std::lock_guard lock(s.state_mutex);
  out = s.state;
  return true;
}

std::string InputHub::SlotDevice(int slot) const {
  if (slot < 0 || static_cast<size_t>(slot) >= slots_.size()) return {};
  const Slot& s = *slots_[static_cast<size_t>(slot)];
  std::lock_guard lock(s.state_mutex);
  return s.device_path;
}

std::vector<DeviceInfo> InputHub::Devices() const {
  std::lock_guard lock(devices_mutex_);
  return devices_;
}

void InputHub::Log(const std::string& message) const {
  if (options_.log) {
    options_.log(message);
  } else {
    std::fprintf(stderr, "input: %s\n", message.c_str());
  }
}

void InputHub::ScanLoop() {
  while (!stop_) {
    ScanOnce();
    std::unique_lock lock(scan_mutex_);
    scan_wake_.wait_for(lock, std::chrono::milliseconds(options_.scan_interval_ms),
                        [this] { return stop_.load() || rescan_.exchange(false); });
  }
}

void InputHub::ScanOnce() {
  std::map<std::string, int64_t>& retry_at = retry_at_;
  std::vector<std::pair<DeviceSource*, DeviceInfo>> found;
  for (auto& source : sources_) {
    for (DeviceInfo& d : source->Enumerate()) found.emplace_back(source.get(), std::move(d));
  }
  {
    std::lock_guard lock(devices_mutex_);
    devices_.clear();
    for (const auto& [source, device] : found) devices_.push_back(device);
  }
  const int64_t now = NowNs();
  // Finished readers: reap, and note the devices they asked not to retry soon.
  for (auto& slot : slots_) {
    if (slot->busy) continue;
    if (slot->reader.joinable()) slot->reader.join();
    std::lock_guard lock(slot->state_mutex);
    if (slot->device_path.starts_with("!")) {
      retry_at[slot->device_path.substr(1)] = now + int64_t{options_.retry_after_ms} * 1000000;
    }
    slot->device_path.clear();
  }
  for (auto& slot : slots_) {
    if (slot->busy) continue;
    if (slot->reader.joinable()) slot->reader.join();  // finished: reap before reuse
    for (const auto& [source, device] : found) {
      if (!slot->selector.Matches(device)) continue;
      bool taken = false;
      for (const auto& other : slots_) {
        if (other.get() == slot.get() || !other->busy) continue;
        std::lock_guard lock(other->state_mutex);
        taken = taken || other->device_path == device.path;
      }
      if (taken) continue;
      if (const auto it = retry_at.find(device.path); it != retry_at.end() && it->second > now) {
        continue;
      }
      std::string error;
      std::unique_ptr<DeviceConnection> connection = source->Open(device, error);
      if (connection == nullptr) {
        Log("cannot open " + Describe(device) + ": " + error);
        retry_at[device.path] = now + int64_t{options_.retry_after_ms} * 1000000;
        continue;
      }
      // Mark the slot before the thread starts so the next scan does not open it twice; the
      // thread clears `busy` when it ends and requests a retry delay through `retry_at` by
      // setting device_path to "!" + path (read here on the next scan).
      slot->busy = true;
      {
        std::lock_guard lock(slot->state_mutex);
        slot->device_path = device.path;
      }
      // Init-capture: clang 14 cannot capture a structured binding by name.
      slot->reader = std::thread([this, s = slot.get(), c = std::move(connection),
                                  d = device]() mutable { ReadLoop(s, std::move(c), d); });
      break;
    }
  }
}

void InputHub::ReadLoop(Slot* slot, std::unique_ptr<DeviceConnection> connection,
                        DeviceInfo device) {
  bool penalise = false;
  std::string error;
  std::unique_ptr<ReportDecoder> decoder = MakeDecoder(device, connection->descriptor(), error);
  if (decoder == nullptr) {
    Log("dropping " + Describe(device) + ": " + error);
    penalise = true;
  } else {
    const PadMapping* mapping =
        options_.mappings != nullptr ? options_.mappings->Find(device) : nullptr;
    if (mapping == nullptr) Log("no pad mapping for " + Describe(device) + ": raw values only");
    PadMapper mapper(mapping);
    std::unique_ptr<ProtocolSession> session = MakeSession(device);
    DecodedReport report;
    decoder->Reserve(report);
    std::vector<Packet> outgoing;
    std::vector<uint8_t> buffer(1024);
    PadSnapshot local;
    local.connected = true;
    local.generation = ++slot->generation;
    local.vendor_id = device.vendor_id;
    local.product_id = device.product_id;
    {
      std::lock_guard lock(slot->state_mutex);
      slot->state = local;
    }
    Log("connected " + Describe(device) + " (" + std::string(decoder->protocol()) + ")");
    auto flush = [&] {
      for (const Packet& p : outgoing) {
        if (!connection->Write(p)) Log("write to " + Describe(device) + " failed");
      }
      outgoing.clear();
    };
    if (session != nullptr) {
      session->Start(outgoing);
      flush();
    }
    int bad_in_a_row = 0;
    uint64_t bad_total = 0;
    while (!stop_) {
      const int n = connection->Read(buffer, options_.read_timeout_ms);
      if (n < 0) {
        Log("device gone: " + Describe(device));
        break;
      }
      if (n == 0) {
        if (session != nullptr) {
          session->OnIdle(outgoing);
          flush();
        }
        continue;
      }
      const std::span<const uint8_t> bytes(buffer.data(), static_cast<size_t>(n));
      if (session != nullptr) {
        session->OnInput(bytes, outgoing);
        flush();
      }
      const DecodeStatus status = decoder->Decode(bytes, report);
      if (status == DecodeStatus::kNotInput) continue;
      if (status == DecodeStatus::kError) {
        ++bad_total;
        if (bad_total <= 5 || (bad_total & (bad_total - 1)) == 0) {  // rate-limited
          Log(Describe(device) + ": " + std::string(report.message()) + " (" +
              std::to_string(bad_total) + " so far)");
        }
        if (++bad_in_a_row >= options_.max_bad_reports) {
          Log("dropping " + Describe(device) + ": " + std::to_string(bad_in_a_row) +
              " undecodable reports in a row");
          penalise = true;
          break;
        }
        continue;
      }
      bad_in_a_row = 0;
      mapper.Apply(report, local.pad);
      for (const UsageValue& u : report.usages) {
        RawControl* target = nullptr;
        for (size_t i = 0; i < local.raw_count && target == nullptr; ++i) {
          if (u.name == local.raw[i].name) target = &local.raw[i];
        }
        if (target == nullptr && local.raw_count < kMaxRawControls &&
            u.name.size() < sizeof(target->name)) {
          target = &local.raw[local.raw_count++];
          std::memcpy(target->name, u.name.data(), u.name.size());
          target->name[u.name.size()] = '\0';
        }
        if (target != nullptr) target->raw = u.raw;
      }
      for (const AxisValue& a : report.axes) {
        for (size_t i = 0; i < local.raw_count; ++i) {
          if (a.name == local.raw[i].name) {
            local.raw[i].axis = static_cast<float>(a.value);
            local.raw[i].is_axis = true;
          }
        }
      }
      for (size_t h = 0; h < report.hats.size() && h < local.hats.size(); ++h) {
        local.hats[h] = static_cast<int8_t>(report.hats[h].direction);
      }
      if (report.button_first != 0) {
        for (uint32_t b = report.button_first; b <= report.button_last && b <= 32; ++b) {
          local.raw_buttons_lo &= ~(1u << (b - 1));
        }
        for (const uint32_t b : report.buttons) {
          if (b >= 1 && b <= 32) local.raw_buttons_lo |= 1u << (b - 1);
        }
      }
      ++local.reports;
      local.last_report_ns = NowNs();
      std::lock_guard lock(slot->state_mutex);
      slot->state = local;
    }
  }
  connection.reset();  // close before the scanner may reopen the path
  {
    std::lock_guard lock(slot->state_mutex);
    slot->state.connected = false;
    slot->device_path = penalise ? "!" + device.path : std::string();
  }
  slot->busy = false;
  rescan_ = true;
  scan_wake_.notify_all();
}

}  // namespace posecast::input
