// One live entity as the tick thread holds it: its graph instance, placement and rig, the
// per-tick outputs (model matrix, history), and its stream state once somebody subscribed.
// Built whole on the control side (EntityRegistry::Create), handed to the tick by a command;
// from then on only the tick thread (and the workers it runs) touch it, except `stream`, which
// the control side attaches once.
#pragma once

#include <atomic>
#include <cstdint>
#include <glm/glm.hpp>
#include <memory>
#include <string>
#include <vector>

#include "anim/graph/graph_instance.h"
#include "protocol/messages.h"
#include "protocol/stream_sender.h"
#include "server/daemon/pose_history.h"
#include "server/daemon/rig_asset.h"
#include "server/daemon/snapshot_shadows.h"
#include "server/daemon/wander.h"

namespace posecast::daemon {

// Test and test-and-set: the block cache's critical sections are a table scan and one copy.
class SpinLock final : public protocol::CacheLock {
 public:
  void lock() override {
    while (held_.exchange(true, std::memory_order_acquire)) {
      while (held_.load(std::memory_order_relaxed)) {
      }
    }
  }
  void unlock() override { held_.store(false, std::memory_order_release); }

 private:
  std::atomic<bool> held_{false};
};

// The sending side of an entity's stream (protocol/stream_sender.h) with its quantiser scratch.
// Subscribers are encoded on several workers, so the source's block cache takes a lock.
struct EntityStream {
  explicit EntityStream(const LoadedRig& rig, uint32_t entity_id)
      : source(rig.codec, entity_id), scratch(static_cast<size_t>(rig.codec.num_joints())) {
    source.cache().SetLock(&cache_lock);
  }
  EntityStream(const EntityStream&) = delete;
  EntityStream& operator=(const EntityStream&) = delete;
  protocol::StreamSource source;
  std::vector<glm::mat4> scratch;
  SpinLock cache_lock;
  uint64_t hits_counted = 0, misses_counted = 0;  // of source.cache(), in the metrics already
};

struct Entity {
  Entity() = default;
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;
  ~Entity() { delete stream.load(std::memory_order_acquire); }

  uint32_t id = 0;
  std::string name, graph_name;
  std::shared_ptr<const LoadedRig> rig;
  std::shared_ptr<const graph::GraphDef> def;
  protocol::Placement placement;
  glm::mat4 placement_matrix{1.0f};
  std::unique_ptr<graph::GraphInstance> instance;
  std::shared_ptr<Shadow> shadow;
  Wander wander;

  // Per-tick outputs (written by the worker that evaluated it, read after the join).
  glm::mat4 model{1.0f};
  std::vector<float> morphs;
  std::shared_ptr<WorldHistory> history;

  // Attached (once, owned here) by the control side when the entity is first subscribed; null
  // until then: an entity nobody watches is never quantised.
  std::atomic<EntityStream*> stream{nullptr};
  // The newest tick some subscriber sends this entity compact (the demand pass sets it; the
  // quantise pass reads it after the join). -1: never.
  std::atomic<int64_t> compact_wanted{-1};

  // This tick's exact pose for the stream and raw blocks.
  protocol::PoseInput RawInput(uint32_t tick) const {
    protocol::PoseInput in;
    in.tick = tick;
    in.palette = instance->palette();
    in.model = model;
    in.morph_weights = morphs;
    return in;
  }
};

}  // namespace posecast::daemon
