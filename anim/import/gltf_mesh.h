// Internal to anim/import: mesh decoding (positions, normals, skin sets, indices, morph targets).
#pragma once

#include <string>
#include <vector>

#include "anim/import/gltf_document.h"
#include "anim/import/gltf_import.h"

namespace posecast::anim::import::detail {

// Decodes every mesh. Checks attribute types and counts, index ranges, that every primitive has
// as many morph targets as mesh.weights (when given); renormalises skin weights (warning when a
// vertex's weights do not sum to 1).
bool ReadMeshes(const Document& doc, std::vector<Mesh>* meshes, std::vector<std::string>* warnings,
                std::string* error);

}  // namespace posecast::anim::import::detail
