// Minimal PNG encoder (8-bit RGB or RGBA, not interlaced, filter 0) on zlib.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

namespace posecast::view {

// rows top to bottom, width * channels bytes each; channels 3 (RGB) or 4 (RGBA).
bool EncodePng(std::span<const uint8_t> pixels, int width, int height, int channels,
               std::vector<uint8_t>* out, std::string* error);
bool WritePng(const std::filesystem::path& path, std::span<const uint8_t> pixels, int width,
              int height, int channels, std::string* error);

}  // namespace posecast::view
