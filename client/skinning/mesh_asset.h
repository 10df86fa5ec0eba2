// A rig's skinned mesh from its glTF/GLB bytes (what the daemon serves by content hash): every
// primitive of the skin's mesh concatenated into one SkinMesh. Parsing only, no animation.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>

#include "client/skinning/skin_mesh.h"

namespace posecast::skinning {

struct MeshAsset {
  SkinMesh mesh;
  int num_joints = 0;      // the skin's palette length
  int num_morph_weights = 0;
  glm::vec3 min{0.0f};     // bind-pose mesh-local bounds
  glm::vec3 max{0.0f};
  // Vertex range of each glTF primitive inside mesh (first vertex, count).
  std::vector<std::pair<int, int>> primitive_vertices;
};

// Parses the bytes (glTF or GLB) and takes skin `skin` (its mesh). False with a one-line
// message naming the asset and the problem when anything does not parse or fit.
bool LoadMeshAsset(std::span<const uint8_t> bytes, std::string_view display_name, int skin,
                   MeshAsset* out, std::string* error);
bool LoadMeshAssetFile(const std::filesystem::path& path, int skin, MeshAsset* out,
                       std::string* error);

}  // namespace posecast::skinning
