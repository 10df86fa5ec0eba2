// Frame bodies (PROTOCOL.md §6): a server tick followed by entity blocks (palette_codec.h). The
// same body travels in a TCP PaletteFrame message and in a UDP frame datagram.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "protocol/wire.h"

namespace posecast::protocol {

inline constexpr int kMaxBlocksPerFrame = 255;

// Writes tick (u32) and block count (u8) into a caller buffer, then blocks written by the
// codec into remaining() and committed one by one; Finish patches the count.
class FrameBuilder {
 public:
  FrameBuilder(std::span<uint8_t> out, uint32_t tick);
  // Space for the next block (empty once full or failed).
  std::span<uint8_t> remaining() const;
  // Accepts a block of `bytes` just written at remaining().data(). False past 255 blocks.
  bool Commit(size_t bytes);
  // Bytes of the finished frame body, or 0 when the buffer could not hold the header.
  size_t Finish();
  int block_count() const { return blocks_; }

 private:
  std::span<uint8_t> out_;
  size_t pos_ = 0;
  int blocks_ = 0;
  bool ok_ = false;
};

// A parsed frame body: blocks stays borrowed from the input; read them with ReadBlockHeader.
struct FrameView {
  uint32_t tick = 0;
  int block_count = 0;
  std::span<const uint8_t> blocks;
};

// Reads a frame body that must fill `body` exactly: every block header well formed, nothing
// after the last block. Decoding each block's payload is left to the caller (per entity).
WireError ReadFrame(std::span<const uint8_t> body, FrameView& view);

}  // namespace posecast::protocol
