#include "client/skinning/mesh_asset.h"

#include <algorithm>
#include <fstream>
#include <iterator>
#include <vector>

#include "anim/import/gltf_import.h"

namespace posecast::skinning {
namespace {

bool FromAsset(const anim::import::Asset& asset, int skin, MeshAsset* out, std::string* error) {
  const std::string where = asset.name + ": skins[" + std::to_string(skin) + "]";
  if (skin < 0 || skin >= static_cast<int>(asset.skins.size())) {
    *error = asset.name + ": no skin " + std::to_string(skin) + " (" +
             std::to_string(asset.skins.size()) + " skins)";
    return false;
  }
  const anim::import::Rig& rig = asset.skins[static_cast<size_t>(skin)];
  if (rig.mesh < 0 || rig.mesh >= static_cast<int>(asset.meshes.size())) {
    *error = where + ": no skinned mesh";
    return false;
  }
  const anim::import::Mesh& src = asset.meshes[static_cast<size_t>(rig.mesh)];
  MeshAsset result;
  SkinMesh& m = result.mesh;
  result.num_joints = rig.skeleton.num_joints();
  result.num_morph_weights = src.num_targets();
  m.num_targets = src.num_targets();
  // Every primitive must agree on the number of skin sets for one vertex layout; missing sets
  // of a primitive with fewer are zero weights.
  for (const anim::import::Primitive& p : src.primitives) {
    m.num_sets = std::max(m.num_sets, static_cast<int>(p.joints.size()));
  }
  bool all_normals = true;
  for (const anim::import::Primitive& p : src.primitives) all_normals &= !p.normals.empty();
  size_t total = 0;
  for (const anim::import::Primitive& p : src.primitives) total += p.positions.size();
  const size_t sets = static_cast<size_t>(m.num_sets);
  const size_t targets = static_cast<size_t>(m.num_targets);
  m.positions.reserve(total);
  m.joints.assign(total * sets, {0, 0, 0, 0});
  m.weights.assign(total * sets, glm::vec4(0.0f));
  m.target_positions.assign(total * targets, glm::vec3(0.0f));
  m.target_normals.assign(total * targets, glm::vec3(0.0f));
  for (size_t pi = 0; pi < src.primitives.size(); ++pi) {
    const anim::import::Primitive& p = src.primitives[pi];
    const size_t base = m.positions.size();
    const size_t count = p.positions.size();
    result.primitive_vertices.emplace_back(static_cast<int>(base), static_cast<int>(count));
    m.positions.insert(m.positions.end(), p.positions.begin(), p.positions.end());
    if (all_normals) m.normals.insert(m.normals.end(), p.normals.begin(), p.normals.end());
    for (size_t s = 0; s < p.joints.size(); ++s) {
      for (size_t v = 0; v < count; ++v) {
        m.joints[(base + v) * sets + s] = p.joints[s][v];
        m.weights[(base + v) * sets + s] = p.weights[s][v];
      }
    }
    for (size_t t = 0; t < targets && t < p.target_positions.size(); ++t) {
      for (size_t v = 0; v < count && v < p.target_positions[t].size(); ++v) {
        m.target_positions[t * total + base + v] = p.target_positions[t][v];
      }
    }
    for (size_t t = 0; t < targets && t < p.target_normals.size(); ++t) {
      for (size_t v = 0; v < count && v < p.target_normals[t].size(); ++v) {
        m.target_normals[t * total + base + v] = p.target_normals[t][v];
      }
    }
    if (p.indices.empty()) {
      for (size_t v = 0; v + 2 < count; v += 3) {
        for (size_t k = 0; k < 3; ++k) m.indices.push_back(static_cast<uint32_t>(base + v + k));
      }
    } else {
      for (uint32_t i : p.indices) m.indices.push_back(static_cast<uint32_t>(base) + i);
    }
  }
  if (m.positions.empty()) {
    *error = where + ": mesh has no vertices";
    return false;
  }
  if (const std::string problem = m.Finalize(); !problem.empty()) {
    *error = where + ": mesh " + src.name + ": " + problem;
    return false;
  }
  if (m.min_palette_size() > result.num_joints) {
    *error = where + ": mesh refers to joint " + std::to_string(m.min_palette_size() - 1) +
             " but the skin has " + std::to_string(result.num_joints);
    return false;
  }
  result.min = result.max = m.positions[0];
  for (const glm::vec3& p : m.positions) {
    result.min = glm::min(result.min, p);
    result.max = glm::max(result.max, p);
  }
  *out = std::move(result);
  return true;
}

}  // namespace

bool LoadMeshAsset(std::span<const uint8_t> bytes, std::string_view display_name, int skin,
                   MeshAsset* out, std::string* error) {
  anim::import::Asset asset;
  if (!anim::import::ImportMemory(bytes, display_name, {}, &asset, error)) return false;
  return FromAsset(asset, skin, out, error);
}

bool LoadMeshAssetFile(const std::filesystem::path& path, int skin, MeshAsset* out,
                       std::string* error) {
  anim::import::Asset asset;
  if (!anim::import::ImportFile(path, &asset, error)) return false;
  return FromAsset(asset, skin, out, error);
}

}  // namespace posecast::skinning
