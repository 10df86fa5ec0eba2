#include "server/daemon/hit_scene.h"

#include <algorithm>
#include <cmath>

namespace posecast::daemon {
namespace {

// Cells per entity at most (on average), so a crowd packed in a corner cannot make the grid
// large: the cell grows instead.
constexpr size_t kCellsPerEntity = 4;

float MaxColumnLength(const glm::mat4& m) {
  return std::max(
      {glm::length(glm::vec3(m[0])), glm::length(glm::vec3(m[1])), glm::length(glm::vec3(m[2]))});
}

}  // namespace

void PosedScene::Build(uint32_t tick, std::span<const HitTarget> targets) {
  tick_ = tick;
  complete_ = true;
  entities_.clear();
  capsules_.clear();
  joints_.clear();
  std::vector<glm::mat4> palette;
  glm::mat4 model(1.0f);
  for (const HitTarget& target : targets) {
    if (target.capsules.empty()) continue;  // a rig without capsules: nothing to hit
    if (target.history == nullptr || !target.history->FindPalette(tick, palette, model) ||
        palette.size() != target.capsules.size()) {
      complete_ = false;
      continue;
    }
    Entity e;
    e.id = target.entity_id;
    e.first = static_cast<uint32_t>(capsules_.size());
    glm::vec3 lo(INFINITY), hi(-INFINITY);
    for (size_t j = 0; j < palette.size(); ++j) {
      const anim::Capsule& bind = target.capsules[j];
      if (!(bind.radius > 0.0f)) continue;
      const glm::mat4 m = model * palette[j];
      anim::Capsule posed;
      posed.a = glm::vec3(m * glm::vec4(bind.a, 1.0f));
      posed.b = glm::vec3(m * glm::vec4(bind.b, 1.0f));
      posed.radius = bind.radius * MaxColumnLength(m);
      lo = glm::min(lo, glm::min(posed.a, posed.b) - posed.radius);
      hi = glm::max(hi, glm::max(posed.a, posed.b) + posed.radius);
      capsules_.push_back(posed);
      joints_.push_back(static_cast<uint16_t>(j));
    }
    e.count = static_cast<uint32_t>(capsules_.size()) - e.first;
    if (e.count == 0) continue;
    e.center = 0.5f * (lo + hi);
    e.radius = 0.5f * glm::length(hi - lo);
    if (!std::isfinite(e.radius)) {
      capsules_.resize(e.first);
      joints_.resize(e.first);
      continue;
    }
    entities_.push_back(e);
  }
  BuildGrid();
}

void PosedScene::BuildGrid() {
  starts_.assign(1, 0);
  items_.clear();
  nx_ = nz_ = 0;
  if (entities_.empty()) return;
  glm::vec2 lo(INFINITY), hi(-INFINITY);
  float max_radius = 0.0f;
  for (const Entity& e : entities_) {
    const glm::vec2 c(e.center.x, e.center.z);
    lo = glm::min(lo, c - e.radius);
    hi = glm::max(hi, c + e.radius);
    max_radius = std::max(max_radius, e.radius);
  }
  const glm::vec2 size = glm::max(hi - lo, glm::vec2(1e-3f));
  const size_t n = entities_.size();
  // About one entity per cell where they are spread out, at least an entity's width.
  cell_ = std::max(2.0f * max_radius, std::sqrt(size.x * size.y / static_cast<float>(n)));
  const auto cells = [&](float cell) {
    return std::max(1.0f, std::ceil(size.x / cell)) * std::max(1.0f, std::ceil(size.y / cell));
  };
  while (cells(cell_) > static_cast<float>(kCellsPerEntity * n + 16)) cell_ *= 1.5f;
  lo_ = lo;
  nx_ = static_cast<int>(std::max(1.0f, std::ceil(size.x / cell_)));
  nz_ = static_cast<int>(std::max(1.0f, std::ceil(size.y / cell_)));
  const auto range = [&](const Entity& e, int* x0, int* x1, int* z0, int* z1) {
    const auto index = [&](float v, float origin, int count) {
      return std::clamp(static_cast<int>(std::floor((v - origin) / cell_)), 0, count - 1);
    };
    *x0 = index(e.center.x - e.radius, lo_.x, nx_);
    *x1 = index(e.center.x + e.radius, lo_.x, nx_);
    *z0 = index(e.center.z - e.radius, lo_.y, nz_);
    *z1 = index(e.center.z + e.radius, lo_.y, nz_);
  };
  // Counting sort of (cell, entity) pairs.
  starts_.assign(static_cast<size_t>(nx_) * static_cast<size_t>(nz_) + 1, 0);
  int x0, x1, z0, z1;
  for (const Entity& e : entities_) {
    range(e, &x0, &x1, &z0, &z1);
    for (int z = z0; z <= z1; ++z) {
      for (int x = x0; x <= x1; ++x) ++starts_[static_cast<size_t>(z * nx_ + x) + 1];
    }
  }
  for (size_t c = 1; c < starts_.size(); ++c) starts_[c] += starts_[c - 1];
  items_.resize(starts_.back());
  std::vector<uint32_t> fill(starts_.begin(), starts_.end() - 1);
  for (uint32_t i = 0; i < entities_.size(); ++i) {
    range(entities_[i], &x0, &x1, &z0, &z1);
    for (int z = z0; z <= z1; ++z) {
      for (int x = x0; x <= x1; ++x) items_[fill[static_cast<size_t>(z * nx_ + x)]++] = i;
    }
  }
}

bool PosedScene::CastEntity(const Entity& e, const HitRay& ray, float max_t,
                            HitResult* best) const {
  bool any = false;
  for (uint32_t k = e.first; k < e.first + e.count; ++k) {
    float t = 0.0f;
    if (anim::RayCapsule(ray.origin, ray.direction, max_t, capsules_[k], &t) &&
        (!best->hit || t < best->distance)) {
      best->hit = true;
      best->entity_id = e.id;
      best->joint = joints_[k];
      best->distance = t;
      max_t = t;
      any = true;
    }
  }
  return any;
}

HitResult PosedScene::Cast(const HitRay& ray, std::span<const uint32_t> only) const {
  HitResult best;
  if (nx_ == 0 || !(ray.max_distance > 0.0f)) return best;
  const glm::vec3& o = ray.origin;
  const glm::vec3& d = ray.direction;
  // The part of the ray over the grid's rectangle (x, z), within [0, max_distance].
  float t0 = 0.0f, t1 = ray.max_distance;
  const float lo[2] = {lo_.x, lo_.y};
  const float hi[2] = {lo_.x + static_cast<float>(nx_) * cell_,
                       lo_.y + static_cast<float>(nz_) * cell_};
  const float od[2][2] = {{o.x, d.x}, {o.z, d.z}};
  for (int axis = 0; axis < 2; ++axis) {
    const float p = od[axis][0], v = od[axis][1];
    if (v == 0.0f) {
      if (p < lo[axis] || p > hi[axis]) return best;
      continue;
    }
    float a = (lo[axis] - p) / v, b = (hi[axis] - p) / v;
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
  }
  if (!(t0 <= t1)) return best;
  // Amanatides-Woo traversal of the cells from t0 on.
  const glm::vec3 start = o + t0 * d;
  int ix = std::clamp(static_cast<int>(std::floor((start.x - lo_.x) / cell_)), 0, nx_ - 1);
  int iz = std::clamp(static_cast<int>(std::floor((start.z - lo_.y) / cell_)), 0, nz_ - 1);
  const int step_x = d.x > 0.0f ? 1 : -1, step_z = d.z > 0.0f ? 1 : -1;
  const auto next_boundary = [&](float p, float v, float origin, int i) {
    if (v == 0.0f) return INFINITY;
    const float edge = origin + static_cast<float>(v > 0.0f ? i + 1 : i) * cell_;
    return (edge - p) / v;
  };
  float next_x = next_boundary(o.x, d.x, lo_.x, ix), next_z = next_boundary(o.z, d.z, lo_.y, iz);
  const float delta_x = d.x != 0.0f ? cell_ / std::fabs(d.x) : INFINITY;
  const float delta_z = d.z != 0.0f ? cell_ / std::fabs(d.z) : INFINITY;
  // Entities span a few cells: the last few tested are not tested again.
  uint32_t recent[16];
  size_t recent_count = 0;
  for (;;) {
    const size_t cell = static_cast<size_t>(iz * nx_ + ix);
    for (uint32_t k = starts_[cell]; k < starts_[cell + 1]; ++k) {
      const uint32_t index = items_[k];
      if (std::find(recent, recent + std::min<size_t>(recent_count, 16), index) !=
          recent + std::min<size_t>(recent_count, 16)) {
        continue;
      }
      recent[recent_count++ % 16] = index;
      const Entity& e = entities_[index];
      if (!only.empty() && !std::binary_search(only.begin(), only.end(), e.id)) continue;
      const float max_t = best.hit ? best.distance : ray.max_distance;
      float t = 0.0f;
      if (!anim::RaySphere(o, d, max_t, e.center, e.radius, &t)) continue;
      CastEntity(e, ray, max_t, &best);
    }
    const float leave = std::min(next_x, next_z);
    if (leave > t1 || (best.hit && leave > best.distance)) break;
    if (next_x < next_z) {
      ix += step_x;
      next_x += delta_x;
    } else {
      iz += step_z;
      next_z += delta_z;
    }
    if (ix < 0 || ix >= nx_ || iz < 0 || iz >= nz_) break;
  }
  if (best.hit) best.point = o + best.distance * d;
  return best;
}

size_t PosedScene::bytes() const {
  return sizeof(*this) + entities_.capacity() * sizeof(Entity) +
         capsules_.capacity() * sizeof(anim::Capsule) + joints_.capacity() * sizeof(uint16_t) +
         (starts_.capacity() + items_.capacity()) * sizeof(uint32_t);
}

void HitSceneCache::Keep(std::shared_ptr<const PosedScene> scene) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& s : scenes_) {
    if (s->tick() == scene->tick()) return;
  }
  if (scenes_.size() == kScenes) scenes_.erase(scenes_.begin());
  scenes_.push_back(std::move(scene));
}

}  // namespace posecast::daemon
