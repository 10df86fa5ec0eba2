// The default character as plain generated data (the offline "raw" form), before it is written
// as glTF. Everything is in metres, Y up, facing +Z, the character's left on +X.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

namespace posecast::default_rig {

// Joints are listed parents-first; glTF node i is joint i, and the skin lists them in the same
// order. Rest (= bind) local transforms are kept in double: they are rounded to float only
// when written, so the clips solved against them stay consistent.
struct RawJoint {
  std::string name;
  int parent = -1;
  glm::dvec3 translation{0.0};            // rest local translation
  glm::dquat rotation{1.0, 0.0, 0.0, 0.0};  // rest local rotation
  // Bind-pose world frame and the bone segment used for skin weights (joint to tip).
  glm::dvec3 world_position{0.0};
  glm::dquat world_rotation{1.0, 0.0, 0.0, 0.0};
  glm::dvec3 bone_tip{0.0};
  bool weighted = true;  // false for the root: it carries motion, no skin
};

struct RawMorphTarget {
  std::string name;
  std::vector<glm::vec3> position_deltas;  // one per vertex
};

struct RawMesh {
  std::vector<glm::vec3> positions;  // bind pose, mesh node at identity
  std::vector<glm::vec3> normals;
  std::vector<std::array<uint8_t, 4>> joints;  // skin joint indices
  std::vector<std::array<float, 4>> weights;   // sum exactly 1 (multiples of 2^-16)
  std::vector<uint16_t> indices;               // triangles, counter-clockwise from outside
  std::vector<RawMorphTarget> targets;
};

enum class RawPath : uint8_t { kTranslation, kRotation, kWeights };

struct RawChannel {
  int node = 0;  // glTF node index (joints, or the mesh node for weights)
  RawPath path = RawPath::kRotation;
  std::vector<float> values;  // per key: 3 (T), 4 (R, x y z w) or target count (weights)
};

// A foot contact window in seconds on the clip's timeline: while it lasts the joint stays on
// one point of the ground in the clip's own space (the root joint moves forward, +Z, at
// speed_mps).
struct RawContact {
  std::string joint;
  double start = 0.0;
  double end = 0.0;
};

struct RawClip {
  std::string name;
  double duration = 0.0;
  double speed_mps = 0.0;  // forward speed the cycle is made for (0 for idle and wave)
  std::vector<float> times;  // shared by every channel; first 0, last = duration
  std::vector<RawChannel> channels;
  std::vector<RawContact> contacts;
};

struct RawCharacter {
  std::vector<RawJoint> joints;
  std::vector<glm::mat4> inverse_binds;  // per joint, inverse of the bind-pose world matrix
  RawMesh mesh;
  std::vector<RawClip> clips;
  int mesh_node = 0;  // glTF node index of the skinned mesh node (after the joints)
};

// Builds skeleton, mesh, weights and morph target (rig_builder.cc).
void BuildRig(RawCharacter& character);
// Appends the procedural clips idle, walk, run, wave (clip_builder.cc). Needs BuildRig first.
void BuildClips(RawCharacter& character);
// The whole character, generated once per process.
const RawCharacter& DefaultRawCharacter();

}  // namespace posecast::default_rig
