#include "server/daemon/rig_asset.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "anim/default_rig/default_character.h"
#include "anim/import/gltf_import.h"
#include "anim/local_to_model_job.h"
#include "anim/palette_job.h"
#include "protocol/crypto.h"

namespace posecast::daemon {

glm::mat4 MeshWorld(const anim::Skeleton& skeleton, std::span<const anim::Transform> local) {
  glm::mat4 world(1.0f);
  for (int slot = skeleton.mesh_slot; slot >= 0 && slot < static_cast<int>(local.size());
       slot = skeleton.parents[static_cast<size_t>(slot)]) {
    world = anim::ToMatrix(local[static_cast<size_t>(slot)]) * world;
  }
  return world;
}

bool BuildSkinCodec(const anim::import::Asset& asset, const std::string& name, SkinCodec* out,
                    std::string* error) {
  if (asset.skins.empty()) {
    *error = name + ": the asset has no skin (posecastd streams skinning palettes)";
    return false;
  }
  const anim::import::Rig& skin = asset.skins.front();
  if (skin.mesh < 0 || skin.mesh >= static_cast<int>(asset.meshes.size())) {
    *error = name + ": the first skin has no skinned mesh";
    return false;
  }
  const anim::Skeleton& skeleton = skin.skeleton;
  const int joints = skeleton.num_joints();
  if (joints == 0 || joints > protocol::kMaxJoints) {
    *error = name + ": joint count " + std::to_string(joints) + " outside [1, 1024]";
    return false;
  }
  for (int j = 0; j < joints; ++j) {
    out->joint_names.push_back(skeleton.names[static_cast<size_t>(skeleton.joint_slots[static_cast<size_t>(j)])].substr(0, protocol::kMaxNameBytes));
  }

  // Rest pose: FK, palette and skinned positions give H and the rest mesh world matrix.
  std::vector<glm::mat4> models(static_cast<size_t>(skeleton.num_slots()));
  std::vector<glm::mat4> palette(static_cast<size_t>(joints));
  anim::LocalToModelJob fk;
  fk.skeleton = &skeleton;
  fk.input = skeleton.rest_pose;
  fk.output = models;
  anim::PaletteJob pj;
  pj.skeleton = &skeleton;
  pj.models = models;
  pj.palette = palette;
  if (!fk.Run() || !pj.Run()) {
    *error = name + ": rest pose does not evaluate";
    return false;
  }
  const glm::mat4 mesh_world =
      skeleton.mesh_slot >= 0 ? models[static_cast<size_t>(skeleton.mesh_slot)] : glm::mat4(1.0f);

  std::vector<glm::vec3> positions;
  std::vector<glm::u16vec4> vertex_joints;
  std::vector<glm::vec4> vertex_weights;
  glm::vec3 lo(INFINITY), hi(-INFINITY);
  for (const anim::import::Primitive& prim : asset.meshes[static_cast<size_t>(skin.mesh)].primitives) {
    if (prim.joints.empty()) continue;
    for (size_t v = 0; v < prim.positions.size(); ++v) {
      // Every influence of every JOINTS_n/WEIGHTS_n set moves the vertex, as renderers skin
      // it: each set is an entry of its own for the lever arms (RigSource takes 4 per entry).
      glm::vec4 skinned(0.0f);
      for (size_t set = 0; set < prim.joints.size(); ++set) {
        glm::u16vec4 ji(0);
        glm::vec4 w(0.0f);
        bool any = false;
        for (int k = 0; k < 4; ++k) {
          const uint32_t joint = prim.joints[set][v][static_cast<size_t>(k)];
          const float weight = prim.weights[set][v][k];
          if (joint >= static_cast<uint32_t>(joints) || !(weight > 0.0f)) continue;
          ji[k] = static_cast<uint16_t>(joint);
          w[k] = weight;
          any = true;
          skinned += weight * (palette[joint] * glm::vec4(prim.positions[v], 1.0f));
        }
        if (!any) continue;
        positions.push_back(prim.positions[v]);
        vertex_joints.push_back(ji);
        vertex_weights.push_back(w);
      }
      const glm::vec3 world = glm::vec3(mesh_world * glm::vec4(glm::vec3(skinned), 1.0f));
      lo = glm::min(lo, world);
      hi = glm::max(hi, world);
    }
  }
  if (positions.empty()) {
    *error = name + ": the skinned mesh has no skinned vertices";
    return false;
  }
  out->size_h = glm::length(hi - lo);
  out->mesh_world = mesh_world;

  protocol::RigSource rs;
  rs.slot_parents = skeleton.parents;
  rs.joint_slots = skeleton.joint_slots;
  rs.inverse_binds = skeleton.inverse_binds;
  rs.positions = positions;
  rs.vertex_joints = vertex_joints;
  rs.vertex_weights = vertex_weights;
  rs.num_morph_weights = skeleton.num_morph_weights();
  rs.tolerance = protocol::ToleranceForSize(out->size_h, mesh_world);
  std::string codec_error;
  if (protocol::BuildRigCodec(rs, out->codec, &codec_error) != protocol::WireError::kNone) {
    *error = name + ": rig codec: " + codec_error;
    return false;
  }
  return true;
}

std::vector<anim::Capsule> BuildSkinCapsules(const anim::import::Asset& asset) {
  if (asset.skins.empty()) return {};
  const anim::import::Rig& skin = asset.skins.front();
  if (skin.mesh < 0 || skin.mesh >= static_cast<int>(asset.meshes.size())) return {};
  const anim::Skeleton& skeleton = skin.skeleton;
  const size_t joints = static_cast<size_t>(skeleton.num_joints());
  // Each joint's nearest ancestor that is a joint.
  std::vector<int> joint_of_slot(static_cast<size_t>(skeleton.num_slots()), -1);
  for (size_t j = 0; j < joints; ++j) {
    joint_of_slot[static_cast<size_t>(skeleton.joint_slots[j])] = static_cast<int>(j);
  }
  std::vector<int16_t> parents(joints, -1);
  for (size_t j = 0; j < joints; ++j) {
    for (int slot = skeleton.parents[static_cast<size_t>(skeleton.joint_slots[j])]; slot >= 0;
         slot = skeleton.parents[static_cast<size_t>(slot)]) {
      if (joint_of_slot[static_cast<size_t>(slot)] >= 0) {
        parents[j] = static_cast<int16_t>(joint_of_slot[static_cast<size_t>(slot)]);
        break;
      }
    }
  }
  std::vector<glm::vec3> positions;
  std::vector<glm::u16vec4> vertex_joints;
  std::vector<glm::vec4> vertex_weights;
  for (const anim::import::Primitive& prim :
       asset.meshes[static_cast<size_t>(skin.mesh)].primitives) {
    for (size_t v = 0; v < prim.positions.size() && !prim.joints.empty(); ++v) {
      std::vector<std::pair<float, uint32_t>> influences;
      for (size_t set = 0; set < prim.joints.size(); ++set) {
        for (int k = 0; k < 4; ++k) {
          const uint32_t joint = prim.joints[set][v][static_cast<size_t>(k)];
          const float weight = prim.weights[set][v][k];
          if (joint < joints && weight > 0.0f) influences.emplace_back(weight, joint);
        }
      }
      if (influences.empty()) continue;
      std::sort(influences.begin(), influences.end(), [](const auto& x, const auto& y) {
        return x.first != y.first ? x.first > y.first : x.second < y.second;
      });
      glm::u16vec4 ji(0);
      glm::vec4 w(0.0f);
      for (size_t k = 0; k < influences.size() && k < 4; ++k) {
        ji[static_cast<int>(k)] = static_cast<uint16_t>(influences[k].second);
        w[static_cast<int>(k)] = influences[k].first;
      }
      positions.push_back(prim.positions[v]);
      vertex_joints.push_back(ji);
      vertex_weights.push_back(w);
    }
  }
  std::vector<anim::Capsule> capsules(joints);
  anim::CapsuleJob job;
  job.joint_parents = parents;
  job.inverse_binds = skeleton.inverse_binds;
  job.positions = positions;
  job.vertex_joints = vertex_joints;
  job.vertex_weights = vertex_weights;
  job.capsules = capsules;
  if (!job.Run()) return {};
  return capsules;
}

bool ApplyCapsuleOverrides(const anim::Skeleton& skeleton, std::span<const CapsuleOverride> changes,
                           const std::vector<std::string>& joint_names,
                           std::vector<anim::Capsule>& capsules, std::string* error) {
  for (const CapsuleOverride& c : changes) {
    size_t j = 0;
    while (j < joint_names.size() && joint_names[j] != c.joint) ++j;
    if (j == joint_names.size() || j >= capsules.size()) {
      *error = "capsules." + c.joint + ": the rig has no such joint";
      return false;
    }
    if (c.has_ends) {
      const glm::mat4 bind = glm::inverse(skeleton.inverse_binds[j]);
      capsules[j].a = glm::vec3(bind * glm::vec4(c.from, 1.0f));
      capsules[j].b = glm::vec3(bind * glm::vec4(c.to, 1.0f));
    }
    if (c.radius >= 0.0f) capsules[j].radius = c.radius;
  }
  return true;
}

std::shared_ptr<const LoadedRig> LoadRigAsset(const std::string& name, const std::string& source,
                                              std::string* error,
                                              std::span<const CapsuleOverride> capsules) {
  auto loaded = std::make_shared<LoadedRig>();
  loaded->name = name;
  loaded->source = source;
  anim::import::Asset asset;
  if (source == "default") {
    loaded->bytes = default_rig::DefaultCharacterGlb();
    if (!anim::import::ImportMemory(loaded->bytes, "default", {}, &asset, error)) return nullptr;
  } else {
    std::ifstream in(source, std::ios::binary);
    if (!in) {
      *error = source + ": cannot read the file";
      return nullptr;
    }
    std::stringstream buffer;
    buffer << in.rdbuf();
    const std::string text = buffer.str();
    if (text.size() > protocol::kMaxAssetBytes) {
      *error = source + ": larger than the protocol's asset limit";
      return nullptr;
    }
    loaded->bytes.assign(text.begin(), text.end());
    // A .gltf may reference external buffers: import from the file so they resolve.
    if (!anim::import::ImportFile(source, &asset, error)) return nullptr;
  }
  loaded->hash = protocol::Sha256(loaded->bytes);
  loaded->warnings = asset.warnings;
  SkinCodec built;
  if (!BuildSkinCodec(asset, name, &built, error)) return nullptr;
  loaded->codec = std::move(built.codec);
  loaded->size_h = built.size_h;
  loaded->joint_names = std::move(built.joint_names);
  loaded->capsules = BuildSkinCapsules(asset);
  if (!ApplyCapsuleOverrides(asset.skins.front().skeleton, capsules, loaded->joint_names,
                             loaded->capsules, error)) {
    *error = name + ": " + *error;
    return nullptr;
  }
  anim::import::Rig& skin = asset.skins.front();
  if (skin.mesh >= 0 && static_cast<size_t>(skin.mesh) < asset.meshes.size()) {
    loaded->morph_names = asset.meshes[static_cast<size_t>(skin.mesh)].target_names;
  }
  auto rig = std::make_shared<graph::Rig>();
  rig->skeleton = std::move(skin.skeleton);
  rig->clips = std::move(skin.clips);
  loaded->rig = std::move(rig);
  return loaded;
}

}  // namespace posecast::daemon
