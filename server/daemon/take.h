// Takes: a recorded performance of one entity, written incrementally as JSON lines
// (format in server/input/README.md, "Takes"). The tick thread only copies fixed-size records
// into preallocated single-producer/single-consumer rings (never allocates, never blocks; a full
// ring drops the record and counts it); a writer thread formats them and flushes the file at
// least every 200 ms, so a kill -9 loses well under a second.
#pragma once

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "anim/graph/graph_instance.h"
#include "anim/transform.h"

namespace posecast::daemon {

struct TakeHeader {
  std::string entity;
  std::string graph, graph_path;  // config name and "default" / absolute graph file
  std::string graph_label;        // GraphDef::source_label (part of the snapshot's identity)
  std::string rig, rig_path;      // config name and "default" / absolute glTF file
  int tick_rate = 60;
  int64_t start_tick = 0;  // first tick recorded after the snapshot
  std::vector<std::string> params;
  std::vector<std::string> slots;  // skeleton slot names
  std::string snapshot;            // GraphInstance::Snapshot() bytes (state before start_tick)
};

// One input applied to the instance (in application order within a tick).
struct TakeWrite {
  enum class Kind : uint8_t { kSet, kFire, kJoint, kClearJoint, kTarget, kClearTarget, kMorph };
  Kind kind = Kind::kSet;
  int index = 0;  // parameter, skeleton slot, target slot or morph weight (kMorph: weight)
  graph::Value value;
  graph::JointOverride joint;
  glm::vec3 target{0.0f};
  float weight = 1.0f;
};

struct TakePad {
  bool connected = false;
  uint64_t reports = 0;
  float axes[6] = {};
  uint32_t buttons = 0;
};

class TakeWriter {
 public:
  ~TakeWriter();
  TakeWriter(const TakeWriter&) = delete;
  TakeWriter& operator=(const TakeWriter&) = delete;

  // Creates the file (not the header yet). `num_slots` bounds the pose records.
  static std::unique_ptr<TakeWriter> Open(const std::filesystem::path& file, int num_slots,
                                          std::string* error);
  const std::filesystem::path& path() const { return path_; }

  // Once, before any record (allocates: called when the take starts).
  void Begin(TakeHeader header);
  // Tick thread; false (record dropped) when the ring is full.
  bool Pad(int64_t tick, const TakePad& pad);
  bool Write(int64_t tick, const TakeWrite& write);
  bool Pose(int64_t tick, int advance, uint64_t hash, std::span<const anim::Transform> local);
  uint64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }
  // Drains, flushes, syncs and closes (also done by the destructor).
  void Close();

 private:
  struct Record {
    enum class Type : uint8_t { kPad, kWrite, kPose } type = Type::kPad;
    int64_t tick = 0;
    int advance = 0;
    uint64_t hash = 0;
    TakePad pad;
    TakeWrite write;
  };
  TakeWriter() = default;
  bool PushRecord(const Record& r);
  void Run();
  void Drain();

  std::filesystem::path path_;
  std::FILE* file_ = nullptr;
  int num_slots_ = 0;
  std::vector<Record> records_;
  std::vector<anim::Transform> poses_;  // pose ring: pose_capacity_ * num_slots_
  size_t pose_capacity_ = 0;
  std::atomic<uint64_t> head_{0}, tail_{0};            // records (producer, consumer)
  std::atomic<uint64_t> pose_head_{0}, pose_tail_{0};  // poses
  std::atomic<uint64_t> dropped_{0};
  uint64_t dropped_written_ = 0;
  std::mutex header_mutex_;
  std::string header_line_;
  std::atomic<bool> begun_{false};
  bool header_written_ = false;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  std::string line_;  // writer thread scratch
};

}  // namespace posecast::daemon
