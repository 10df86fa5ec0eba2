#include "server/daemon/take.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <chrono>
#include <cinttypes>
#include <cstring>
#include <nlohmann/json.hpp>

namespace posecast::daemon {
namespace {

constexpr size_t kRecordCapacity = 8192;  // > 2 minutes of one write per tick at 60 Hz
constexpr size_t kPoseCapacity = 256;     // ~4 s of poses at 60 Hz
constexpr auto kFlushEvery = std::chrono::milliseconds(200);
constexpr auto kSyncEvery = std::chrono::milliseconds(1000);

// Shortest text that reads back as the same float (bit exact).
void AppendFloat(std::string& out, float v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.9g", static_cast<double>(v));
  out += buffer;
}
void AppendInt(std::string& out, int64_t v) {
  char buffer[24];
  const auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, v);
  out.append(buffer, static_cast<size_t>(end - buffer));
}
void AppendFloats(std::string& out, const float* v, size_t n) {
  out += '[';
  for (size_t i = 0; i < n; ++i) {
    if (i > 0) out += ',';
    AppendFloat(out, v[i]);
  }
  out += ']';
}

std::string Hex(std::string_view bytes) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string out;
  out.reserve(bytes.size() * 2);
  for (unsigned char c : bytes) {
    out += kDigits[c >> 4];
    out += kDigits[c & 15];
  }
  return out;
}

}  // namespace

std::unique_ptr<TakeWriter> TakeWriter::Open(const std::filesystem::path& file, int num_slots,
                                             std::string* error) {
  std::unique_ptr<TakeWriter> w(new TakeWriter());
  w->path_ = file;
  w->file_ = std::fopen(file.c_str(), "wbx");
  if (w->file_ == nullptr) {
    *error = file.string() + ": cannot create the take: " + std::strerror(errno);
    return nullptr;
  }
  w->num_slots_ = std::max(0, num_slots);
  w->records_.resize(kRecordCapacity);
  w->pose_capacity_ = kPoseCapacity;
  w->poses_.resize(kPoseCapacity * static_cast<size_t>(w->num_slots_));
  w->line_.reserve(1 << 16);
  w->thread_ = std::thread([p = w.get()] { p->Run(); });
  return w;
}

TakeWriter::~TakeWriter() { Close(); }

void TakeWriter::Begin(TakeHeader h) {
  nlohmann::json j;
  j["posecast_take"] = 1;
  j["entity"] = h.entity;
  j["graph"] = h.graph;
  j["graph_path"] = h.graph_path;
  j["graph_label"] = h.graph_label;
  j["rig"] = h.rig;
  j["rig_path"] = h.rig_path;
  j["tick_rate"] = h.tick_rate;
  j["start_tick"] = h.start_tick;
  j["params"] = h.params;
  j["slots"] = h.slots;
  j["snapshot"] = Hex(h.snapshot);
  std::lock_guard lock(header_mutex_);
  header_line_ = j.dump() + "\n";
  begun_.store(true, std::memory_order_release);
}

bool TakeWriter::PushRecord(const Record& r) {
  const uint64_t head = head_.load(std::memory_order_relaxed);
  if (head - tail_.load(std::memory_order_acquire) >= records_.size()) {
    dropped_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  records_[head % records_.size()] = r;
  head_.store(head + 1, std::memory_order_release);
  return true;
}

bool TakeWriter::Pad(int64_t tick, const TakePad& pad) {
  Record r;
  r.type = Record::Type::kPad;
  r.tick = tick;
  r.pad = pad;
  return PushRecord(r);
}

bool TakeWriter::Write(int64_t tick, const TakeWrite& write) {
  Record r;
  r.type = Record::Type::kWrite;
  r.tick = tick;
  r.write = write;
  return PushRecord(r);
}

bool TakeWriter::Pose(int64_t tick, int advance, uint64_t hash,
                      std::span<const anim::Transform> local) {
  const uint64_t ph = pose_head_.load(std::memory_order_relaxed);
  if (ph - pose_tail_.load(std::memory_order_acquire) >= pose_capacity_ ||
      head_.load(std::memory_order_relaxed) - tail_.load(std::memory_order_acquire) >=
          records_.size()) {
    dropped_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  const size_t n = std::min(local.size(), static_cast<size_t>(num_slots_));
  anim::Transform* dst = poses_.data() + (ph % pose_capacity_) * static_cast<size_t>(num_slots_);
  std::copy(local.begin(), local.begin() + static_cast<ptrdiff_t>(n), dst);
  pose_head_.store(ph + 1, std::memory_order_release);
  Record r;
  r.type = Record::Type::kPose;
  r.tick = tick;
  r.advance = advance;
  r.hash = hash;
  return PushRecord(r);
}

void TakeWriter::Drain() {
  if (!header_written_) {
    if (!begun_.load(std::memory_order_acquire)) return;  // records wait for the header
    std::lock_guard lock(header_mutex_);
    std::fputs(header_line_.c_str(), file_);
    header_written_ = true;
  }
  const uint64_t head = head_.load(std::memory_order_acquire);
  uint64_t tail = tail_.load(std::memory_order_relaxed);
  for (; tail < head; ++tail) {
    const Record& r = records_[tail % records_.size()];
    std::string& s = line_;
    s.clear();
    s += "{\"t\":";
    AppendInt(s, r.tick);
    switch (r.type) {
      case Record::Type::kPad:
        s += ",\"pad\":{\"connected\":";
        s += r.pad.connected ? "true" : "false";
        s += ",\"reports\":";
        AppendInt(s, static_cast<int64_t>(r.pad.reports));
        s += ",\"axes\":";
        AppendFloats(s, r.pad.axes, 6);
        s += ",\"buttons\":";
        AppendInt(s, r.pad.buttons);
        s += "}";
        break;
      case Record::Type::kWrite: {
        const TakeWrite& w = r.write;
        switch (w.kind) {
          case TakeWrite::Kind::kSet: {
            s += ",\"set\":";
            AppendInt(s, w.index);
            s += ",\"v\":";
            const float xyz[3] = {w.value.x, w.value.y, w.value.z};
            AppendFloats(s, xyz, 3);
            s += ",\"i\":";
            AppendInt(s, w.value.i);
            break;
          }
          case TakeWrite::Kind::kFire:
            s += ",\"fire\":";
            AppendInt(s, w.index);
            break;
          case TakeWrite::Kind::kJoint: {
            s += ",\"joint\":";
            AppendInt(s, w.index);
            s += ",\"q\":";
            const float q[4] = {w.joint.rotation.w, w.joint.rotation.x, w.joint.rotation.y,
                                w.joint.rotation.z};
            AppendFloats(s, q, 4);
            s += ",\"tr\":";
            AppendFloats(s, &w.joint.translation.x, 3);
            s += ",\"has_tr\":";
            s += w.joint.has_translation ? "true" : "false";
            s += ",\"model\":";
            s += w.joint.model_space ? "true" : "false";
            s += ",\"w\":";
            AppendFloat(s, w.joint.weight);
            break;
          }
          case TakeWrite::Kind::kClearJoint:
            s += ",\"clear_joint\":";
            AppendInt(s, w.index);
            break;
          case TakeWrite::Kind::kTarget:
            s += ",\"target\":";
            AppendInt(s, w.index);
            s += ",\"p\":";
            AppendFloats(s, &w.target.x, 3);
            s += ",\"w\":";
            AppendFloat(s, w.weight);
            break;
          case TakeWrite::Kind::kClearTarget:
            s += ",\"clear_target\":";
            AppendInt(s, w.index);
            break;
          case TakeWrite::Kind::kMorph:
            s += ",\"morph\":";
            AppendInt(s, w.index);
            s += ",\"w\":";
            AppendFloat(s, w.weight);
            break;
        }
        break;
      }
      case Record::Type::kPose: {
        char hash[24];
        std::snprintf(hash, sizeof hash, "%016" PRIx64, r.hash);
        s += ",\"adv\":";
        AppendInt(s, r.advance);
        s += ",\"hash\":\"";
        s += hash;
        s += "\",\"pose\":[";
        const uint64_t pt = pose_tail_.load(std::memory_order_relaxed);
        const anim::Transform* p =
            poses_.data() + (pt % pose_capacity_) * static_cast<size_t>(num_slots_);
        for (int k = 0; k < num_slots_; ++k) {
          if (k > 0) s += ',';
          const anim::Transform& t = p[k];
          const float v[10] = {t.translation.x, t.translation.y, t.translation.z, t.rotation.x,
                               t.rotation.y,    t.rotation.z,    t.rotation.w,    t.scale.x,
                               t.scale.y,       t.scale.z};
          AppendFloats(s, v, 10);
        }
        s += ']';
        pose_tail_.store(pt + 1, std::memory_order_release);
        break;
      }
    }
    s += "}\n";
    std::fwrite(s.data(), 1, s.size(), file_);
  }
  tail_.store(tail, std::memory_order_release);
  const uint64_t dropped = dropped_.load(std::memory_order_relaxed);
  if (dropped != dropped_written_) {
    std::fprintf(file_, "{\"dropped\":%" PRIu64 "}\n", dropped);
    dropped_written_ = dropped;
  }
}

void TakeWriter::Run() {
  auto last_flush = std::chrono::steady_clock::now();
  auto last_sync = last_flush;
  while (!stop_.load(std::memory_order_acquire)) {
    Drain();
    const auto now = std::chrono::steady_clock::now();
    if (now - last_flush >= kFlushEvery) {
      std::fflush(file_);  // in the kernel from here: survives a kill -9
      last_flush = now;
    }
    if (now - last_sync >= kSyncEvery) {
      ::fdatasync(::fileno(file_));
      last_sync = now;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  Drain();
}

void TakeWriter::Close() {
  if (file_ == nullptr) return;
  stop_.store(true, std::memory_order_release);
  if (thread_.joinable()) thread_.join();
  std::fflush(file_);
  ::fdatasync(::fileno(file_));
  std::fclose(file_);
  file_ = nullptr;
}

}  // namespace posecast::daemon
