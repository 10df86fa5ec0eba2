#include "protocol/frame.h"

#include "protocol/palette_codec.h"

namespace posecast::protocol {

FrameBuilder::FrameBuilder(std::span<uint8_t> out, uint32_t tick) : out_(out) {
  if (out_.size() < 5) return;
  for (int i = 0; i < 4; ++i) out_[i] = static_cast<uint8_t>(tick >> (8 * i));
  out_[4] = 0;
  pos_ = 5;
  ok_ = true;
}

std::span<uint8_t> FrameBuilder::remaining() const {
  if (!ok_ || blocks_ >= kMaxBlocksPerFrame) return {};
  return out_.subspan(pos_);
}

bool FrameBuilder::Commit(size_t bytes) {
  if (!ok_ || blocks_ >= kMaxBlocksPerFrame || bytes > out_.size() - pos_) return false;
  pos_ += bytes;
  ++blocks_;
  return true;
}

size_t FrameBuilder::Finish() {
  if (!ok_) return 0;
  out_[4] = static_cast<uint8_t>(blocks_);
  return pos_;
}

WireError ReadFrame(std::span<const uint8_t> body, FrameView& view) {
  ByteReader r(body);
  FrameView v;
  uint8_t count = 0;
  if (!r.Uint<uint32_t>(v.tick, 0, 0xFFFFFFFFu) || !r.Uint<uint8_t>(count, 0, 255)) {
    return r.error();
  }
  v.block_count = count;
  const size_t start = r.position();
  for (int i = 0; i < v.block_count; ++i) {
    BlockHeader h;
    if (!ReadBlockHeader(r, h)) return r.error();
  }
  if (r.remaining() != 0) return WireError::kTrailingBytes;
  v.blocks = body.subspan(start);
  view = v;
  return WireError::kNone;
}

}  // namespace posecast::protocol
