// Hit queries (lag compensation): the entities' hit capsules posed at one past tick from their
// pose histories, with a uniform grid over the entities' bounds on the ground plane (x, z), so a
// ray visits only the cells it crosses and tests only the entities registered there, nearest
// cells first, and stops once the next cell starts beyond the nearest hit found.
//
// A scene is built once per (catalogue, tick) on the first query at that tick and kept in the
// catalogue's HitSceneCache for the queries after it (shots land at the few ticks shooters saw);
// the ticks of a pose history do not change while they are in the window, so a kept scene stays
// true. Building reads every entity's pose at the tick (FindPalette), so it costs about what a
// pose query per entity costs; a cast costs a few cells and capsules.
#pragma once

#include <cstdint>
#include <glm/glm.hpp>
#include <memory>
#include <mutex>
#include <span>
#include <vector>

#include "anim/capsule.h"
#include "server/daemon/pose_history.h"

namespace posecast::daemon {

struct HitTarget {
  uint32_t entity_id = 0;
  const WorldHistory* history = nullptr;
  std::span<const anim::Capsule> capsules;  // per joint, bind space (LoadedRig::capsules)
};

struct HitRay {
  glm::vec3 origin{0.0f};
  glm::vec3 direction{0.0f, 0.0f, 1.0f};  // unit length
  float max_distance = 1000.0f;
};

struct HitResult {
  bool hit = false;
  uint32_t entity_id = 0;
  int joint = 0;
  float distance = 0.0f;
  glm::vec3 point{0.0f};
};

class PosedScene {
 public:
  // Poses every target's capsules at `tick`; a target whose history does not hold the tick is
  // left out (complete() is then false).
  void Build(uint32_t tick, std::span<const HitTarget> targets);
  // The nearest hit; only entities in `only` (sorted ids) when it is not empty.
  HitResult Cast(const HitRay& ray, std::span<const uint32_t> only = {}) const;

  uint32_t tick() const { return tick_; }
  bool complete() const { return complete_; }
  size_t entities() const { return entities_.size(); }
  size_t bytes() const;

 private:
  struct Entity {
    uint32_t id = 0;
    uint32_t first = 0, count = 0;  // its capsules in capsules_ / joints_
    glm::vec3 center{0.0f};
    float radius = 0.0f;
  };
  bool CastEntity(const Entity& e, const HitRay& ray, float max_t, HitResult* best) const;
  void BuildGrid();

  uint32_t tick_ = 0;
  bool complete_ = true;
  std::vector<Entity> entities_;
  std::vector<anim::Capsule> capsules_;  // posed, world space
  std::vector<uint16_t> joints_;
  // The grid: cells of cell_ metres from lo_ (x, z), nx_ by nz_; cell c's entities are
  // items_[starts_[c] .. starts_[c + 1]).
  glm::vec2 lo_{0.0f};
  float cell_ = 1.0f;
  int nx_ = 0, nz_ = 0;
  std::vector<uint32_t> starts_, items_;
};

// The scenes of the last few ticks queried, for one catalogue (its entities do not change).
class HitSceneCache {
 public:
  static constexpr size_t kScenes = 4;
  // The scene of `tick`, built from targets() when not kept (targets is called only then).
  template <class Targets>
  std::shared_ptr<const PosedScene> At(uint32_t tick, Targets&& targets) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (const auto& s : scenes_) {
        if (s->tick() == tick) return s;
      }
    }
    auto scene = std::make_shared<PosedScene>();
    scene->Build(tick, targets());
    // A scene built while the tick was still being recorded (an entity not there yet) serves
    // this query only.
    if (scene->complete()) Keep(scene);
    return scene;
  }

 private:
  void Keep(std::shared_ptr<const PosedScene> scene);
  std::mutex mutex_;
  std::vector<std::shared_ptr<const PosedScene>> scenes_;  // newest last
};

}  // namespace posecast::daemon
