// The embedded default character: a generated humanoid (23 joints, metres, Y up, facing +Z),
// a skinned capsule mesh with a breathing morph target, and the procedural clips idle, walk,
// run and wave. Walk and run are in place; their glTF animation extras give speed_mps (the
// speed the character must move forward, +Z, for the feet not to slide) and the foot contact
// windows. Used when a command is given the asset name `default`. Its identity on the wire is the
// SHA-256 of these bytes (protocol/crypto.h), like any rig's.
#pragma once

#include <cstdint>
#include <vector>

namespace posecast::default_rig {

// The whole character as a binary glTF 2.0 file. Deterministic: the same bytes on every run
// and machine (generated with IEEE-exact arithmetic only), built once per process.
const std::vector<uint8_t>& DefaultCharacterGlb();

}  // namespace posecast::default_rig
