// glTF 2.0 import: a .gltf (data URIs or external .bin) or .glb file, or the same bytes in
// memory, becomes runtime skeletons and clips (anim/skeleton.h, anim/clip.h) plus decoded mesh
// data. The whole file is validated on load; nothing here throws or asserts on bad input.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "anim/clip.h"
#include "anim/skeleton.h"

namespace posecast::anim::import {

// One mesh primitive, decoded to floats (normalised integers already scaled). Per-vertex arrays
// all have positions.size() entries (normals may be empty).
struct Primitive {
  std::vector<glm::vec3> positions;
  std::vector<glm::vec3> normals;
  // One entry per JOINTS_n / WEIGHTS_n set, n = 0, 1, ... (both sets present for every n).
  std::vector<std::vector<std::array<uint32_t, 4>>> joints;
  std::vector<std::vector<glm::vec4>> weights;  // renormalised over all sets of a vertex
  std::vector<uint32_t> indices;                // empty when the primitive is not indexed
  // Per morph target: deltas per vertex (empty when the target lacks that attribute).
  std::vector<std::vector<glm::vec3>> target_positions;
  std::vector<std::vector<glm::vec3>> target_normals;
  // POSITION accessor min/max as read from the data (not the declared min/max).
  glm::vec3 min{0.0f};
  glm::vec3 max{0.0f};
};

struct Mesh {
  std::string name;                 // glTF name, or "#<mesh index>"
  std::vector<Primitive> primitives;
  std::vector<float> default_weights;  // mesh.weights, else zeros; size = morph target count
  std::vector<std::string> target_names;  // extras.targetNames when given, else empty
  int num_targets() const { return static_cast<int>(default_weights.size()); }
};

// A skeleton and the clips bound to it. clips[i] is animations[i] of the file for every rig
// (a clip may have no tracks on this rig); clip names are the animation names.
struct Rig {
  Skeleton skeleton;
  int skin = -1;       // glTF skin index; -1 for the node rig
  int mesh_node = -1;  // glTF node of the skinned mesh (lowest index with this skin and a mesh)
  int mesh = -1;       // glTF mesh index of mesh_node
  std::vector<Clip> clips;
};

struct Asset {
  std::string name;  // display name used in messages (file name)
  int num_nodes = 0;
  std::vector<Rig> skins;  // one per glTF skin, in file order
  // Every node of the file (parents-first), with every animation; used for files without skins.
  Rig nodes;
  std::vector<Mesh> meshes;  // one per glTF mesh
  std::vector<std::string> warnings;
};

// Loads a .gltf or .glb (decided by content, not extension). On failure returns false and sets
// *error to one line naming the file and the glTF path, e.g.
// "Fox.glb: animations[1].samplers[3]: input has 18 keys, output has 17".
bool ImportFile(const std::filesystem::path& path, Asset* asset, std::string* error);

// Same from memory. display_name names the asset in messages. External buffer URIs are resolved
// against base_dir; with an empty base_dir they are refused.
bool ImportMemory(std::span<const uint8_t> bytes, std::string_view display_name,
                  const std::filesystem::path& base_dir, Asset* asset, std::string* error);

}  // namespace posecast::anim::import
