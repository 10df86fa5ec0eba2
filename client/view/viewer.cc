#include "client/view/viewer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace posecast::view {
namespace {

// Distinct, soft colours per entity.
glm::vec3 ColorFor(size_t index) {
  static const glm::vec3 kColors[] = {{0.85f, 0.62f, 0.42f}, {0.45f, 0.68f, 0.86f},
                                      {0.62f, 0.82f, 0.48f}, {0.88f, 0.52f, 0.62f},
                                      {0.78f, 0.72f, 0.45f}, {0.62f, 0.55f, 0.86f}};
  return kColors[index % (sizeof kColors / sizeof kColors[0])];
}

bool FiniteMatrix(const glm::mat4& m) {
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 4; ++r) {
      if (!std::isfinite(m[c][r])) return false;
    }
  }
  return true;
}

}  // namespace

void Viewer::Log(const std::string& line) {
  std::fprintf(stderr, "posecast-view: %s\n", line.c_str());
  messages_.push_back(line);
  while (messages_.size() > 4) messages_.pop_front();
}

void Viewer::SetProblem(ViewedEntity* e, const std::string& problem) {
  if (problem == e->problem) return;  // said once per change, not per frame
  e->problem = problem;
  if (!problem.empty()) Log(e->name + ": " + problem);
}

int Viewer::MeshFor(const client::EntityState& entity, std::string* error) {
  if (entity.rig_state == nullptr) {
    *error = "rig '" + entity.rig + "' unknown to the daemon";
    return -1;
  }
  const protocol::ContentHash& hash = entity.rig_state->hash;
  auto found = meshes_.find(hash);
  if (found != meshes_.end()) {
    *error = found->second.error;
    return found->second.mesh;
  }
  std::vector<uint8_t> bytes;
  if (!client_->FetchAsset(hash, &bytes, error)) {
    *error = "asset fetch for rig '" + entity.rig + "' failed: " + *error;
    return -1;  // not cached: retried on the next sync
  }
  MeshEntry entry;
  const int joints = entity.rig_state->codec.num_joints();
  skinning::MeshAsset asset;
  std::string parse_error;
  bool parsed = false;
  // The rig's skin is the one whose palette length matches the stream's (skin 0 first).
  for (int skin = 0; skin < 64; ++skin) {
    skinning::MeshAsset candidate;
    if (!skinning::LoadMeshAsset(bytes, entity.rig, skin, &candidate, &parse_error)) {
      if (skin == 0 || parse_error.find("no skin") == std::string::npos) break;
      parse_error = "no skin with " + std::to_string(joints) + " joints in the asset";
      break;
    }
    if (candidate.num_joints == joints) {
      asset = std::move(candidate);
      parsed = true;
      break;
    }
    parse_error = "skin has " + std::to_string(candidate.num_joints) + " joints, the stream " +
                  std::to_string(joints);
  }
  if (parsed) {
    entry.mesh = renderer_->AddMesh(asset, &parse_error);
    entry.num_joints = asset.num_joints;
    entry.min = asset.min;
    entry.max = asset.max;
  }
  if (entry.mesh < 0) entry.error = "mesh asset of rig '" + entity.rig + "': " + parse_error;
  meshes_[hash] = entry;
  *error = entry.error;
  return entry.mesh;
}

void Viewer::SyncEntities() {
  const auto& live = client_->entities();
  // Drop entities the daemon no longer has.
  std::erase_if(entities_, [&](const ViewedEntity& e) {
    return std::none_of(live.begin(), live.end(),
                        [&](const auto& s) { return s->id == e.id && s->name == e.name; });
  });
  for (const auto& state : live) {
    auto it = std::find_if(entities_.begin(), entities_.end(),
                           [&](const ViewedEntity& e) { return e.id == state->id && e.name == state->name; });
    if (it == entities_.end()) {
      ViewedEntity e;
      e.id = state->id;
      e.name = state->name;
      e.rig = state->rig;
      e.color = ColorFor(entities_.size());
      entities_.push_back(std::move(e));
      it = entities_.end() - 1;
    }
    if (it->mesh < 0) {
      std::string error;
      it->mesh = MeshFor(*state, &error);
      SetProblem(&*it, error);
      if (it->mesh >= 0) {
        it->palette.assign(static_cast<size_t>(renderer_->mesh_palette_size(it->mesh)), glm::mat4(1.0f));
        it->morph_weights.assign(static_cast<size_t>(renderer_->mesh_targets(it->mesh)), 0.0f);
      }
    }
  }
  std::sort(entities_.begin(), entities_.end(),
            [](const ViewedEntity& a, const ViewedEntity& b) { return a.name < b.name; });
}

int Viewer::UpdatePoses(double tick) {
  int posed = 0;
  for (ViewedEntity& e : entities_) {
    if (e.mesh < 0) continue;
    client::EntityState* state = client_->FindEntity(e.id);
    if (state == nullptr || state->frames.empty()) {
      posed += e.has_pose;
      continue;
    }
    const int stream_joints = state->rig_state ? state->rig_state->codec.num_joints() : -1;
    if (stream_joints != static_cast<int>(e.palette.size())) {
      SetProblem(&e, "palette has " + std::to_string(stream_joints) + " joints, mesh needs " +
                         std::to_string(e.palette.size()) + "; keeping the last good pose");
      posed += e.has_pose;
      continue;
    }
    sample_palette_.resize(e.palette.size());  // grows once per rig size
    glm::mat4 model(1.0f);
    if (!client_->Sample(e.id, tick, sample_palette_, &model)) {
      posed += e.has_pose;
      continue;
    }
    const bool finite = FiniteMatrix(model) &&
                        std::all_of(sample_palette_.begin(), sample_palette_.end(), FiniteMatrix);
    if (!finite) {
      SetProblem(&e, "palette with non-finite values refused; keeping the last good pose");
      posed += e.has_pose;
      continue;
    }
    std::copy(sample_palette_.begin(), sample_palette_.end(), e.palette.begin());
    e.model = model;
    // Morph weights are not interpolated: those of the frame at or before the tick.
    const uint32_t at = static_cast<uint32_t>(std::max(0.0, std::floor(tick)));
    const client::JitterBuffer::Frame* frame = state->frames.Find(at);
    if (frame == nullptr) frame = state->frames.Find(state->frames.newest_tick());
    if (frame != nullptr && frame->morphs.size() == e.morph_weights.size()) {
      std::copy(frame->morphs.begin(), frame->morphs.end(), e.morph_weights.begin());
    }
    e.has_pose = true;
    e.pose_tick = at;
    SetProblem(&e, "");
    ++posed;
  }
  return posed;
}

bool Viewer::AllHaveTick(uint32_t tick) const {
  for (const ViewedEntity& e : entities_) {
    if (e.mesh < 0) continue;
    const client::EntityState* state = client_->FindEntity(e.id);
    if (state == nullptr) continue;
    if (state->frames.empty() || static_cast<int32_t>(state->frames.newest_tick() - tick) < 0) return false;
  }
  return true;
}

int Viewer::ready_count() const {
  return static_cast<int>(std::count_if(entities_.begin(), entities_.end(),
                                        [](const ViewedEntity& e) { return e.mesh >= 0 && e.has_pose; }));
}

std::vector<std::string> Viewer::entity_names() const {
  std::vector<std::string> names;
  for (const ViewedEntity& e : entities_) {
    if (e.mesh >= 0 && e.has_pose) names.push_back(e.name);
  }
  return names;
}

void Viewer::Render(int width, int height, const OrbitCamera& camera, glm::mat4* view, glm::mat4* proj) {
  items_.clear();
  const int count = ready_count();
  // Grid spacing from the largest rest-pose footprint among the drawn meshes.
  float spacing = 0.0f;
  for (const ViewedEntity& e : entities_) {
    if (e.mesh < 0 || !e.has_pose) continue;
    for (const auto& [hash, entry] : meshes_) {
      if (entry.mesh != e.mesh) continue;
      Bounds b;
      b.AddBox(entry.min, entry.max, glm::mat4(glm::mat3(e.model)));
      spacing = std::max(spacing, 1.3f * std::max(b.max.x - b.min.x, b.max.z - b.min.z));
      spacing = std::max(spacing, 0.6f * (b.max.y - b.min.y));
    }
  }
  Bounds bounds;
  int index = 0;
  for (const ViewedEntity& e : entities_) {
    if (e.mesh < 0 || !e.has_pose) continue;
    DrawItem item;
    item.mesh = e.mesh;
    item.model = GridPlacement(e.model, index++, count, spacing);
    item.palette = e.palette;
    item.morph_weights = e.morph_weights;
    item.color = e.color;
    items_.push_back(item);
    for (const auto& [hash, entry] : meshes_) {
      if (entry.mesh == e.mesh) bounds.AddBox(entry.min, entry.max, item.model);
    }
  }
  camera.Frame(bounds, static_cast<float>(width) / static_cast<float>(std::max(height, 1)), view, proj);
  renderer_->Draw(items_, *view, *proj, width, height, background);
}

}  // namespace posecast::view
