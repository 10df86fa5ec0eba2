// Writes a RawCharacter as binary glTF 2.0 with a fixed JSON key order and byte layout.
#pragma once

#include <cstdint>
#include <vector>

#include "anim/default_rig/raw_character.h"

namespace posecast::default_rig {

std::vector<uint8_t> WriteGlb(const RawCharacter& character);

}  // namespace posecast::default_rig
