#include "protocol/wire.h"

#include <algorithm>
#include <bit>
#include <cmath>

namespace posecast::protocol {

const char* ToString(WireError error) {
  switch (error) {
    case WireError::kNone:
      return "none";
    case WireError::kTruncated:
      return "truncated";
    case WireError::kOutOfRange:
      return "out_of_range";
    case WireError::kTooLarge:
      return "too_large";
    case WireError::kNotFinite:
      return "not_finite";
    case WireError::kBadBool:
      return "bad_bool";
    case WireError::kTrailingBytes:
      return "trailing_bytes";
    case WireError::kUnknownType:
      return "unknown_type";
    case WireError::kBadMagic:
      return "bad_magic";
    case WireError::kUnsupportedVersion:
      return "unsupported_version";
    case WireError::kBufferFull:
      return "buffer_full";
    case WireError::kMissingBaseline:
      return "missing_baseline";
    case WireError::kRigMismatch:
      return "rig_mismatch";
    case WireError::kInvalidRig:
      return "invalid_rig";
    case WireError::kNotRepresentable:
      return "not_representable";
    case WireError::kBadPadding:
      return "bad_padding";
    case WireError::kBadChecksum:
      return "bad_checksum";
  }
  return "unknown_wire_error";
}

namespace {

size_t VarintSize(uint32_t v) {
  size_t n = 1;
  while (v >= 0x80u) {
    v >>= 7;
    ++n;
  }
  return n;
}

}  // namespace

// ---- ByteWriter ----

bool ByteWriter::Raw(const void* data, size_t size) {
  if (error_ != WireError::kNone) return false;
  if (size > out_.size() - pos_) return Fail(WireError::kBufferFull);
  if (size > 0) std::memcpy(out_.data() + pos_, data, size);
  pos_ += size;
  return true;
}

bool ByteWriter::PutLe(uint64_t value, size_t bytes) {
  uint8_t tmp[8];
  for (size_t i = 0; i < bytes; ++i) tmp[i] = static_cast<uint8_t>(value >> (8 * i));
  return Raw(tmp, bytes);
}

bool ByteWriter::Varint(uint32_t& value, uint32_t max) {
  if (value > max) return Fail(WireError::kOutOfRange);
  uint8_t tmp[5];
  size_t n = 0;
  uint32_t v = value;
  while (v >= 0x80u) {
    tmp[n++] = static_cast<uint8_t>(v | 0x80u);
    v >>= 7;
  }
  tmp[n++] = static_cast<uint8_t>(v);
  return Raw(tmp, n);
}

bool ByteWriter::Float(float& value) {
  if (!std::isfinite(value)) return Fail(WireError::kNotFinite);
  return PutLe(std::bit_cast<uint32_t>(value), 4);
}

bool ByteWriter::Bool(bool& value) {
  uint8_t b = value ? 1 : 0;
  return Raw(&b, 1);
}

bool ByteWriter::String(std::string& value, size_t max_bytes) {
  if (value.size() > max_bytes || value.size() > 0xFFFFu) return Fail(WireError::kTooLarge);
  uint16_t n = static_cast<uint16_t>(value.size());
  return Uint<uint16_t>(n, 0, 0xFFFF) && Raw(value.data(), value.size());
}

bool ByteWriter::Blob(std::vector<uint8_t>& value, size_t max_bytes) {
  if (value.size() > max_bytes || value.size() > 0xFFFFFFFFu) return Fail(WireError::kTooLarge);
  uint32_t n = static_cast<uint32_t>(value.size());
  return Uint<uint32_t>(n, 0, 0xFFFFFFFFu) && Raw(value.data(), value.size());
}

bool ByteWriter::Count(size_t& count, size_t max, size_t) {
  if (count > max || count > 0xFFFFu) return Fail(WireError::kTooLarge);
  uint16_t n = static_cast<uint16_t>(count);
  return Uint<uint16_t>(n, 0, 0xFFFF);
}

// ---- ByteMeasurer ----

bool ByteMeasurer::Varint(uint32_t& value, uint32_t max) {
  if (value > max) return Fail(WireError::kOutOfRange);
  return Raw(nullptr, VarintSize(value));
}

bool ByteMeasurer::Float(float& value) {
  if (!std::isfinite(value)) return Fail(WireError::kNotFinite);
  return Raw(nullptr, 4);
}

bool ByteMeasurer::String(std::string& value, size_t max_bytes) {
  if (value.size() > max_bytes || value.size() > 0xFFFFu) return Fail(WireError::kTooLarge);
  return Raw(nullptr, 2 + value.size());
}

bool ByteMeasurer::Blob(std::vector<uint8_t>& value, size_t max_bytes) {
  if (value.size() > max_bytes) return Fail(WireError::kTooLarge);
  return Raw(nullptr, 4 + value.size());
}

bool ByteMeasurer::Count(size_t& count, size_t max, size_t) {
  if (count > max || count > 0xFFFFu) return Fail(WireError::kTooLarge);
  return Raw(nullptr, 2);
}

// ---- ByteReader ----

bool ByteReader::Raw(void* data, size_t size) {
  if (error_ != WireError::kNone) return false;
  if (size > remaining()) return Fail(WireError::kTruncated);
  if (size > 0) std::memcpy(data, in_.data() + pos_, size);
  pos_ += size;
  return true;
}

bool ByteReader::GetLe(uint64_t& value, size_t bytes) {
  uint8_t tmp[8];
  if (!Raw(tmp, bytes)) return false;
  value = 0;
  for (size_t i = 0; i < bytes; ++i) value |= static_cast<uint64_t>(tmp[i]) << (8 * i);
  return true;
}

bool ByteReader::Varint(uint32_t& value, uint32_t max) {
  uint64_t v = 0;
  for (int i = 0; i < 5; ++i) {
    uint8_t b = 0;
    if (!Raw(&b, 1)) return false;
    v |= static_cast<uint64_t>(b & 0x7Fu) << (7 * i);
    if ((b & 0x80u) == 0) {
      // Reject non-minimal encodings (a trailing zero group) so each value has one encoding.
      if (i > 0 && b == 0) return Fail(WireError::kOutOfRange);
      if (v > max) return Fail(WireError::kOutOfRange);
      value = static_cast<uint32_t>(v);
      return true;
    }
  }
  return Fail(WireError::kOutOfRange);
}

bool ByteReader::Float(float& value) {
  uint64_t v = 0;
  if (!GetLe(v, 4)) return false;
  const float f = std::bit_cast<float>(static_cast<uint32_t>(v));
  if (!std::isfinite(f)) return Fail(WireError::kNotFinite);
  value = f;
  return true;
}

bool ByteReader::Bool(bool& value) {
  uint8_t b = 0;
  if (!Raw(&b, 1)) return false;
  if (b > 1) return Fail(WireError::kBadBool);
  value = b == 1;
  return true;
}

bool ByteReader::String(std::string& value, size_t max_bytes) {
  uint16_t n = 0;
  if (!Uint<uint16_t>(n, 0, 0xFFFF)) return false;
  if (n > max_bytes || n > remaining())
    return Fail(n > max_bytes ? WireError::kTooLarge : WireError::kTruncated);
  value.assign(reinterpret_cast<const char*>(in_.data() + pos_), n);
  pos_ += n;
  return true;
}

bool ByteReader::Blob(std::vector<uint8_t>& value, size_t max_bytes) {
  uint32_t n = 0;
  if (!Uint<uint32_t>(n, 0, 0xFFFFFFFFu)) return false;
  if (n > max_bytes) return Fail(WireError::kTooLarge);
  if (n > remaining()) return Fail(WireError::kTruncated);
  value.assign(in_.data() + pos_, in_.data() + pos_ + n);
  pos_ += n;
  return true;
}

bool ByteReader::Count(size_t& count, size_t max, size_t min_element_bytes) {
  uint16_t n = 0;
  if (!Uint<uint16_t>(n, 0, 0xFFFF)) return false;
  if (n > max) return Fail(WireError::kTooLarge);
  if (static_cast<size_t>(n) * min_element_bytes > remaining()) {
    return Fail(WireError::kTruncated);
  }
  count = n;
  return true;
}

bool ByteReader::View(std::span<const uint8_t>& view, size_t size) {
  if (error_ != WireError::kNone) return false;
  if (size > remaining()) return Fail(WireError::kTruncated);
  view = in_.subspan(pos_, size);
  pos_ += size;
  return true;
}

// ---- BitWriter / BitReader ----

namespace {

// Reverses the low `bits` bits of v (1 <= bits <= 32): gamma codes are written top bit first
// into an LSB-first stream.
uint32_t ReverseLow(uint32_t v, int bits) {
  v = ((v >> 1) & 0x55555555u) | ((v & 0x55555555u) << 1);
  v = ((v >> 2) & 0x33333333u) | ((v & 0x33333333u) << 2);
  v = ((v >> 4) & 0x0F0F0F0Fu) | ((v & 0x0F0F0F0Fu) << 4);
  v = ((v >> 8) & 0x00FF00FFu) | ((v & 0x00FF00FFu) << 8);
  v = (v >> 16) | (v << 16);
  return v >> (32 - bits);
}

}  // namespace

bool BitWriter::GammaAny(uint32_t value) {
  if (value == 0) {
    error_ = WireError::kOutOfRange;
    return false;
  }
  const int n = std::bit_width(value) - 1;
  const uint32_t top_first = ReverseLow(value, n + 1);
  if (2 * n + 1 <= 32) return Bits(top_first << n, 2 * n + 1);  // n zeros, then the value
  return Bits(0, n) && Bits(top_first, n + 1);
}

size_t BitWriter::Finish() {
  const size_t tail = static_cast<size_t>((fill_ + 7) / 8);
  for (size_t k = 0; k < tail; ++k) out_[bytes_ + k] = static_cast<uint8_t>(acc_ >> (8 * k));
  return bytes_ + tail;
}

uint64_t BitReader::Peek() const {
  const size_t byte = bit_pos_ >> 3;
  uint64_t word = 0;
  const size_t n = std::min<size_t>(8, in_.size() - std::min(in_.size(), byte));
  for (size_t k = 0; k < n; ++k) word |= static_cast<uint64_t>(in_[byte + k]) << (8 * k);
  return word >> (bit_pos_ & 7);
}

bool BitReader::Bits(uint32_t& value, int bits) {
  if (error_ != WireError::kNone) return false;
  if (bit_pos_ + static_cast<size_t>(bits) > in_.size() * 8) return Fail(WireError::kTruncated);
  value = static_cast<uint32_t>(Peek() & ((uint64_t{1} << bits) - 1u));
  bit_pos_ += static_cast<size_t>(bits);
  return true;
}

bool BitReader::Gamma(uint32_t& value, int max_log2) {
  if (error_ != WireError::kNone) return false;
  // As if read bit by bit: zero number max_log2 + 1 is out of range, running out of bits before
  // a one (or before that zero) is truncation.
  const size_t left = in_.size() * 8 - bit_pos_;
  const int limit = max_log2 + 1;  // <= 32
  const int window = static_cast<int>(std::min<size_t>(left, static_cast<size_t>(limit)));
  const uint64_t head = window == 0 ? 0 : Peek() & ((uint64_t{1} << window) - 1u);
  if (head == 0) return Fail(window == limit ? WireError::kOutOfRange : WireError::kTruncated);
  const int zeros = std::countr_zero(head);
  bit_pos_ += static_cast<size_t>(zeros) + 1;
  if (zeros == 0) {
    value = 1;
    return true;
  }
  if (zeros > 31) return Fail(WireError::kOutOfRange);
  uint32_t low = 0;
  if (!Bits(low, zeros)) return false;
  value = (1u << zeros) | ReverseLow(low, zeros);
  return true;
}

bool BitReader::FinishExact() {
  if (error_ != WireError::kNone) return false;
  const size_t total = in_.size() * 8;
  if (total - bit_pos_ >= 8) return Fail(WireError::kTrailingBytes);
  uint32_t pad = 0;
  const int rest = static_cast<int>(total - bit_pos_);
  if (!Bits(pad, rest)) return false;
  if (pad != 0) return Fail(WireError::kBadPadding);
  return true;
}

}  // namespace posecast::protocol
