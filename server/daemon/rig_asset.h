// A rig the daemon serves: the asset bytes (what clients fetch by content hash), the runtime
// skeleton and clips graphs bind to, and the compact codec table (RigInfo on the wire).
#pragma once

#include <memory>
#include <span>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "anim/capsule.h"
#include "anim/graph/graph_def.h"
#include "anim/import/gltf_import.h"
#include "anim/transform.h"
#include "protocol/messages.h"
#include "protocol/rig_codec.h"

namespace posecast::daemon {

struct LoadedRig {
  std::string name;                  // the config's name ("default" for the embedded character)
  std::string source;                // "default" or the file path
  std::vector<uint8_t> bytes;        // the asset as served (GLB or glTF bytes)
  protocol::ContentHash hash{};      // SHA-256 of bytes
  std::shared_ptr<const graph::Rig> rig;
  protocol::RigCodec codec;          // finalized
  std::vector<std::string> joint_names;  // palette order
  std::vector<std::string> morph_names;  // the skinned mesh's target names (empty: unnamed)
  float size_h = 0.0f;               // world bbox diagonal of the rest-pose skinned mesh
  std::vector<anim::Capsule> capsules;  // hit capsules per joint (palette order), bind space
  std::vector<std::string> warnings;  // the importer's, one line each (logged when loaded)
};

// What the stream needs of an imported asset's first skin, built as every daemon builds it:
// the codec (lever arms from every influence of every skinned vertex), H and the rest-pose
// world(mesh) matrix. False with *error (naming `name`) when the asset has no usable skin.
struct SkinCodec {
  protocol::RigCodec codec;
  float size_h = 0.0f;
  glm::mat4 mesh_world{1.0f};
  std::vector<std::string> joint_names;  // palette order
};
bool BuildSkinCodec(const anim::import::Asset& asset, const std::string& name, SkinCodec* out,
                    std::string* error);

// The hit capsules of the asset's first skin (anim::CapsuleJob over its skinned vertices, each
// vertex's four largest influences over all its JOINTS_n/WEIGHTS_n sets); empty on failure.
std::vector<anim::Capsule> BuildSkinCapsules(const anim::import::Asset& asset);

// A config's change to one joint's derived capsule ([rigs.NAME.capsules] JOINT = {...}): the
// radius (0: no capsule) and/or both segment ends in the joint's bind frame (metres).
struct CapsuleOverride {
  std::string joint;
  float radius = -1.0f;  // < 0: keep the derived radius
  bool has_ends = false;
  glm::vec3 from{0.0f}, to{0.0f};
};
// Applies overrides to capsules (palette order); false with *error naming an unknown joint.
bool ApplyCapsuleOverrides(const anim::Skeleton& skeleton, std::span<const CapsuleOverride> changes,
                           const std::vector<std::string>& joint_names,
                           std::vector<anim::Capsule>& capsules, std::string* error);

// Loads "default" (the embedded character) or a glTF/GLB file. The first skin is used; a file
// without a skinned mesh is refused. Returns null and sets *error (one line) on failure.
std::shared_ptr<const LoadedRig> LoadRigAsset(const std::string& name, const std::string& source,
                                              std::string* error,
                                              std::span<const CapsuleOverride> capsules = {});

// world(meshNode) from a local pose (one Transform per slot); identity without a mesh slot.
glm::mat4 MeshWorld(const anim::Skeleton& skeleton, std::span<const anim::Transform> local);

}  // namespace posecast::daemon
