// Bounded byte and bit streams for the wire format (PROTOCOL.md §2). One Serialize function per
// message is compiled for ByteReader, ByteWriter and ByteMeasurer: every integer has an explicit
// [min, max], every primitive returns bool, and the first failure sticks. The reader holds
// (data, size), never reads past its end and needs no spare bytes. All integers little-endian.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <vector>

namespace posecast::protocol {

// Every way decoding (or encoding into a caller's buffer) can fail. Sticky: the first error a
// stream sees is the one it reports. Values are stable (they appear in logs and metrics).
enum class WireError : uint8_t {
  kNone = 0,
  kTruncated = 1,           // a field runs past the end of the input
  kOutOfRange = 2,          // an integer outside its declared [min, max]
  kTooLarge = 3,            // a length or count above its limit or the bytes remaining
  kNotFinite = 4,           // a float that is NaN or infinite
  kBadBool = 5,             // a bool byte other than 0 or 1
  kTrailingBytes = 6,       // bytes left over after a complete message
  kUnknownType = 7,         // message, datagram or value type not defined in this version
  kBadMagic = 8,            // datagram protocol id mismatch
  kUnsupportedVersion = 9,  // no protocol version in common
  kBufferFull = 10,         // writer: the caller's buffer is too small
  kMissingBaseline = 11,    // compact block names a baseline the receiver does not hold
  kRigMismatch = 12,        // block does not fit the rig (joint range, morph count, codec)
  kInvalidRig = 13,         // rig codec table inconsistent (parents, order, steps)
  kNotRepresentable = 14,   // encoder: pose outside what compact can carry within its bound
  kBadPadding = 15,         // nonzero bits after the last field of a bit-packed payload
  kBadChecksum = 16,        // datagram checksum does not match its bytes (damaged in transit)
};
const char* ToString(WireError error);

// Writes into a caller-provided buffer; never allocates.
class ByteWriter {
 public:
  static constexpr bool kReading = false;
  explicit ByteWriter(std::span<uint8_t> out) : out_(out) {}

  bool Raw(const void* data, size_t size);
  template <class T>
  bool Uint(T& value, T min, T max) {
    if (value < min || value > max) return Fail(WireError::kOutOfRange);
    return PutLe(static_cast<uint64_t>(value), sizeof(T));
  }
  template <class T>
  bool Int(T& value, T min, T max) {
    if (value < min || value > max) return Fail(WireError::kOutOfRange);
    return PutLe(static_cast<uint64_t>(static_cast<std::make_unsigned_t<T>>(value)), sizeof(T));
  }
  bool Varint(uint32_t& value, uint32_t max);
  bool Float(float& value);
  bool Bool(bool& value);
  bool String(std::string& value, size_t max_bytes);
  bool Blob(std::vector<uint8_t>& value, size_t max_bytes);
  template <size_t N>
  bool Fixed(std::array<uint8_t, N>& value) {
    return Raw(value.data(), N);
  }
  // Element count of an array that follows (u16 on the wire).
  bool Count(size_t& count, size_t max, size_t min_element_bytes);

  bool Fail(WireError error) {
    if (error_ == WireError::kNone) error_ = error;
    return false;
  }
  WireError error() const { return error_; }
  size_t size() const { return pos_; }

 private:
  bool PutLe(uint64_t value, size_t bytes);
  std::span<uint8_t> out_;
  size_t pos_ = 0;
  WireError error_ = WireError::kNone;
};

// Counts the bytes a ByteWriter would produce; cannot fail except on range errors.
class ByteMeasurer {
 public:
  static constexpr bool kReading = false;
  bool Raw(const void*, size_t size) {
    pos_ += size;
    return error_ == WireError::kNone;
  }
  template <class T>
  bool Uint(T& value, T min, T max) {
    if (value < min || value > max) return Fail(WireError::kOutOfRange);
    return Raw(nullptr, sizeof(T));
  }
  template <class T>
  bool Int(T& value, T min, T max) {
    if (value < min || value > max) return Fail(WireError::kOutOfRange);
    return Raw(nullptr, sizeof(T));
  }
  bool Varint(uint32_t& value, uint32_t max);
  bool Float(float& value);
  bool Bool(bool&) { return Raw(nullptr, 1); }
  bool String(std::string& value, size_t max_bytes);
  bool Blob(std::vector<uint8_t>& value, size_t max_bytes);
  template <size_t N>
  bool Fixed(std::array<uint8_t, N>&) {
    return Raw(nullptr, N);
  }
  bool Count(size_t& count, size_t max, size_t min_element_bytes);

  bool Fail(WireError error) {
    if (error_ == WireError::kNone) error_ = error;
    return false;
  }
  WireError error() const { return error_; }
  size_t size() const { return pos_; }

 private:
  size_t pos_ = 0;
  WireError error_ = WireError::kNone;
};

// Reads from (data, size). Every read checks the bytes remaining first.
class ByteReader {
 public:
  static constexpr bool kReading = true;
  explicit ByteReader(std::span<const uint8_t> in) : in_(in) {}

  bool Raw(void* data, size_t size);
  template <class T>
  bool Uint(T& value, T min, T max) {
    uint64_t v = 0;
    if (!GetLe(v, sizeof(T))) return false;
    const T t = static_cast<T>(v);
    if (t < min || t > max) return Fail(WireError::kOutOfRange);
    value = t;
    return true;
  }
  template <class T>
  bool Int(T& value, T min, T max) {
    uint64_t v = 0;
    if (!GetLe(v, sizeof(T))) return false;
    const T t = static_cast<T>(static_cast<std::make_unsigned_t<T>>(v));
    if (t < min || t > max) return Fail(WireError::kOutOfRange);
    value = t;
    return true;
  }
  bool Varint(uint32_t& value, uint32_t max);
  bool Float(float& value);
  bool Bool(bool& value);
  bool String(std::string& value, size_t max_bytes);
  bool Blob(std::vector<uint8_t>& value, size_t max_bytes);
  template <size_t N>
  bool Fixed(std::array<uint8_t, N>& value) {
    return Raw(value.data(), N);
  }
  // Reads a u16 count and rejects it when above `max` or when count * min_element_bytes exceeds
  // the bytes remaining, so a forged count cannot make the caller allocate.
  bool Count(size_t& count, size_t max, size_t min_element_bytes);
  // Borrows `size` bytes without copying.
  bool View(std::span<const uint8_t>& view, size_t size);

  bool Fail(WireError error) {
    if (error_ == WireError::kNone) error_ = error;
    return false;
  }
  WireError error() const { return error_; }
  size_t position() const { return pos_; }
  size_t remaining() const { return in_.size() - pos_; }

 private:
  bool GetLe(uint64_t& value, size_t bytes);
  std::span<const uint8_t> in_;
  size_t pos_ = 0;
  WireError error_ = WireError::kNone;
};

namespace detail {
struct GammaCode {
  uint32_t code = 0;  // in stream order, least significant bit first
  int bits = 0;
};
// Elias-gamma codes of 1..63, the ones the compact coder writes most.
inline constexpr std::array<GammaCode, 64> kGammaTable = [] {
  std::array<GammaCode, 64> table{};
  for (uint32_t v = 1; v < table.size(); ++v) {
    int n = 0;
    while ((v >> (n + 1)) != 0) ++n;
    uint32_t top_first = 0;  // v's n + 1 bits reversed
    for (int b = 0; b <= n; ++b) top_first |= ((v >> b) & 1u) << (n - b);
    table[v] = {top_first << n, 2 * n + 1};
  }
  return table;
}();
}  // namespace detail

// Bit-packed payloads (compact palette blocks, PROTOCOL.md §7.4): bits fill each byte from its
// least significant bit up; a value of n bits is written least significant bit first.
class BitWriter {
 public:
  explicit BitWriter(std::span<uint8_t> out) : out_(out) {}
  // Writes the low `bits` bits of value (bits <= 32).
  bool Bits(uint32_t value, int bits) {
    if (error_ != WireError::kNone) return false;
    if (bits_written() + static_cast<size_t>(bits) > out_.size() * 8) {
      error_ = WireError::kBufferFull;
      return false;
    }
    // Bits gather in a 64-bit word and leave it 32 at a time (the hot path of the compact coder:
    // no per-byte loop); what has not left yet is written by Finish.
    acc_ |= (static_cast<uint64_t>(value) & ((uint64_t{1} << bits) - 1u)) << fill_;
    fill_ += bits;
    if (fill_ >= 32) {
      // In range: the capacity check above covers these 32 bits.
      for (int k = 0; k < 4; ++k)
        out_[bytes_ + static_cast<size_t>(k)] = static_cast<uint8_t>(acc_ >> (8 * k));
      bytes_ += 4;
      acc_ >>= 32;
      fill_ -= 32;
    }
    return true;
  }
  // Elias-gamma code of value >= 1: floor(log2 v) zeros, then v's bits from the top one down.
  bool Gamma(uint32_t value) {
    if (value != 0 && value < detail::kGammaTable.size()) {
      return Bits(detail::kGammaTable[value].code, detail::kGammaTable[value].bits);
    }
    return GammaAny(value);
  }
  // Pads to a byte boundary with zero bits; returns bytes used. Writing may go on after it.
  size_t Finish();
  WireError error() const { return error_; }
  size_t bits_written() const { return bytes_ * 8 + static_cast<size_t>(fill_); }

 private:
  bool GammaAny(uint32_t value);
  std::span<uint8_t> out_;
  size_t bytes_ = 0;  // whole bytes stored in out_
  uint64_t acc_ = 0;  // the next fill_ bits, least significant first
  int fill_ = 0;      // < 32 between calls
  WireError error_ = WireError::kNone;
};

class BitReader {
 public:
  explicit BitReader(std::span<const uint8_t> in) : in_(in) {}
  bool Bits(uint32_t& value, int bits);
  // Gamma codes longer than max_log2 (<= 31) leading zeros are rejected (kOutOfRange).
  bool Gamma(uint32_t& value, int max_log2);
  // True when only zero padding (fewer than 8 bits) remains; sets kBadPadding or
  // kTrailingBytes otherwise.
  bool FinishExact();
  bool Fail(WireError error) {
    if (error_ == WireError::kNone) error_ = error;
    return false;
  }
  WireError error() const { return error_; }

 private:
  // The next 57 bits or more from bit_pos_ on (zeros past the end), without consuming them.
  uint64_t Peek() const;
  std::span<const uint8_t> in_;
  size_t bit_pos_ = 0;
  WireError error_ = WireError::kNone;
};

// Zig-zag maps signed to unsigned so small magnitudes stay small: 0,-1,1,-2 -> 0,1,2,3.
inline uint32_t ZigZag(int32_t v) {
  return (static_cast<uint32_t>(v) << 1) ^ static_cast<uint32_t>(v >> 31);
}
inline int32_t UnZigZag(uint32_t u) {
  return static_cast<int32_t>(u >> 1) ^ -static_cast<int32_t>(u & 1u);
}

}  // namespace posecast::protocol
