// Where one receiver's blocks of one tick go (PROTOCOL.md §6 and §8). A StreamSender hands each
// entity to a FrameSink as a block writer; the sink packs blocks into its transport's units:
//   TcpFrameSink       PaletteFrame messages (5-byte header + frame body), a new message every
//                      255 blocks; blocks are never split (a message holds up to 1 MiB).
//   DatagramFrameSink  frame datagrams of at most 1200 bytes, each a complete frame body; an
//                      entity whose block does not fit one datagram is split into joint-range
//                      pieces coded against the same baselines. Datagrams are written as records
//                      [u16 length][datagram] with the 16-byte header left zero: whoever sends
//                      them stamps sequence, acks and checksum (SealDatagram) at send time.
// Both write into one caller buffer and never allocate.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>

#include "protocol/datagram.h"
#include "protocol/frame.h"
#include "protocol/palette_codec.h"
#include "protocol/wire.h"

namespace posecast::protocol {

// Encodes joints `range` ({0, 0}: the whole entity) of one entity's block into `out`, setting
// `written`; kBufferFull when `out` is too small. A plain function pointer and context, so
// calling one costs no allocation.
struct BlockWriter {
  void* context = nullptr;
  WireError (*write)(void* context, JointRange range, std::span<uint8_t> out,
                     size_t& written) = nullptr;
  WireError operator()(JointRange range, std::span<uint8_t> out, size_t& written) const {
    return write(context, range, out, written);
  }
};

class FrameSink {
 public:
  virtual ~FrameSink() = default;
  // Adds one entity of `joints` joints. False when it cannot be written (out of space, or a
  // single joint does not fit a datagram); what was added before stays valid.
  virtual bool Add(int joints, const BlockWriter& write) = 0;
  // Closes the open frame; returns the bytes written into the buffer (0: nothing to send).
  virtual size_t Finish() = 0;
  int blocks() const { return blocks_; }
  int pieces() const { return pieces_; }

 protected:
  int blocks_ = 0, pieces_ = 0;
};

class TcpFrameSink final : public FrameSink {
 public:
  TcpFrameSink(std::span<uint8_t> out, uint32_t tick);
  bool Add(int joints, const BlockWriter& write) override;
  size_t Finish() override;

 private:
  void Close();

  std::span<uint8_t> out_;
  uint32_t tick_;
  size_t pos_ = 0;            // end of the closed messages
  size_t message_start_ = 0;  // where the open message's header goes
  std::optional<FrameBuilder> frame_;
};

inline constexpr size_t kDatagramRecordHeaderBytes = 2;  // u16 datagram length per record

class DatagramFrameSink final : public FrameSink {
 public:
  DatagramFrameSink(std::span<uint8_t> out, uint32_t tick, size_t max_datagram = kMaxDatagramBytes);
  bool Add(int joints, const BlockWriter& write) override;
  size_t Finish() override;
  int datagrams() const { return datagrams_; }

 private:
  bool Open();
  void Close();
  // Writes `range` into the open datagram, opening a fresh one when it does not fit.
  WireError Place(JointRange range, const BlockWriter& write);

  std::span<uint8_t> out_;
  uint32_t tick_;
  size_t max_datagram_;
  size_t pos_ = 0;  // end of the closed records
  size_t record_start_ = 0;
  std::optional<FrameBuilder> frame_;
  int datagrams_ = 0;
};

// Walks the records a DatagramFrameSink wrote: the next datagram (header bytes included, to be
// sealed in place) or false at the end or on a malformed record.
bool NextDatagramRecord(std::span<uint8_t> records, size_t& offset, std::span<uint8_t>& datagram);

// Buffer bytes a sink needs for `blocks` blocks of at most `block_bytes` bytes in all.
size_t TcpFrameBytesBound(size_t block_bytes, size_t blocks);
size_t DatagramFrameBytesBound(size_t block_bytes, size_t blocks);

}  // namespace posecast::protocol
