// A tiny built-in 3x5 pixel font for the HUD line (upper-case letters, digits, punctuation;
// lower case is drawn as upper case, anything else as a box).
#pragma once

#include <cstdint>

namespace posecast::view {

inline constexpr int kGlyphWidth = 3;
inline constexpr int kGlyphHeight = 5;

struct Glyph {
  uint8_t rows[kGlyphHeight];  // bit 2 = left column
  bool Lit(int col, int row) const { return (rows[row] >> (kGlyphWidth - 1 - col)) & 1; }
};

const Glyph& GlyphFor(char c);

}  // namespace posecast::view
