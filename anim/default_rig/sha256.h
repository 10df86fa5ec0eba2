// SHA-256 (FIPS 180-4), used to name the default character's bytes.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>

namespace posecast::default_rig {

std::array<uint8_t, 32> Sha256(std::span<const uint8_t> data);
std::string Sha256Hex(std::span<const uint8_t> data);

}  // namespace posecast::default_rig
