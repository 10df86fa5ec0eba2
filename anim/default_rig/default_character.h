// The embedded default character: a generated humanoid (23 joints, metres, Y up, facing +Z),
// a skinned capsule mesh with a breathing morph target, and the procedural clips idle, walk,
// run and wave. Walk and run carry root motion: their root joint moves forward (+Z) at the
// speed_mps of their glTF animation extras (the feet do not slide), which the default graph
// extracts to move the entity; the extras also give the foot contact windows. Used when a command
// is given the asset name `default`. Its identity on the wire is the SHA-256 of these bytes
// (protocol/crypto.h), like any rig's.
#pragma once

#include <cstdint>
#include <vector>

namespace posecast::default_rig {

// The whole character as a binary glTF 2.0 file. Deterministic: the same bytes on every run
// and machine (generated with IEEE-exact arithmetic only), built once per process.
const std::vector<uint8_t>& DefaultCharacterGlb();

}  // namespace posecast::default_rig
