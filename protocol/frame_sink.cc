#include "protocol/frame_sink.h"

#include <algorithm>
#include <cstring>

#include "protocol/messages.h"

namespace posecast::protocol {

// ---- TCP: PaletteFrame messages ----

TcpFrameSink::TcpFrameSink(std::span<uint8_t> out, uint32_t tick) : out_(out), tick_(tick) {}

void TcpFrameSink::Close() {
  if (!frame_) return;
  const size_t body = frame_->block_count() > 0 ? frame_->Finish() : 0;
  frame_.reset();
  if (body == 0) return;  // an empty message is not kept
  WriteMessageHeader(MessageType::kPaletteFrame, body, out_.subspan(message_start_));
  pos_ = message_start_ + kMessageHeaderBytes + body;
}

bool TcpFrameSink::Add(int /*joints*/, const BlockWriter& write) {
  for (int attempt = 0; attempt < 2; ++attempt) {
    if (frame_ && frame_->block_count() == kMaxBlocksPerFrame) Close();
    if (!frame_) {
      if (pos_ + kMessageHeaderBytes >= out_.size()) return false;
      message_start_ = pos_;
      const size_t room = std::min(out_.size() - pos_ - kMessageHeaderBytes, kMaxMessageBytes - 1);
      frame_.emplace(out_.subspan(pos_ + kMessageHeaderBytes, room), tick_);
    }
    size_t written = 0;
    const WireError err = write(JointRange{}, frame_->remaining(), written);
    if (err == WireError::kNone && frame_->Commit(written)) {
      ++blocks_;
      return true;
    }
    if (err != WireError::kBufferFull && err != WireError::kNone) return false;
    // Full: a fresh message only helps when this one already holds blocks (the 1 MiB message
    // limit), never when the buffer itself is exhausted.
    if (frame_->block_count() == 0) return false;
    Close();
  }
  return false;
}

size_t TcpFrameSink::Finish() {
  Close();
  return pos_;
}

// ---- UDP: frame datagrams ----

DatagramFrameSink::DatagramFrameSink(std::span<uint8_t> out, uint32_t tick, size_t max_datagram)
    : out_(out), tick_(tick), max_datagram_(std::min(max_datagram, kMaxDatagramBytes)) {}

bool DatagramFrameSink::Open() {
  if (frame_) return true;
  const size_t body_at = pos_ + kDatagramRecordHeaderBytes + kDatagramHeaderBytes;
  if (body_at + 16 > out_.size()) return false;
  const size_t body_room = std::min(max_datagram_ - kDatagramHeaderBytes, out_.size() - body_at);
  record_start_ = pos_;
  frame_.emplace(out_.subspan(body_at, body_room), tick_);
  return true;
}

void DatagramFrameSink::Close() {
  if (!frame_) return;
  const size_t body = frame_->block_count() > 0 ? frame_->Finish() : 0;
  frame_.reset();
  if (body == 0) return;  // nothing in it: the record is not kept
  const size_t datagram = kDatagramHeaderBytes + body;
  out_[record_start_] = static_cast<uint8_t>(datagram & 0xFF);
  out_[record_start_ + 1] = static_cast<uint8_t>(datagram >> 8);
  std::memset(out_.data() + record_start_ + kDatagramRecordHeaderBytes, 0, kDatagramHeaderBytes);
  pos_ = record_start_ + kDatagramRecordHeaderBytes + datagram;
  ++datagrams_;
}

WireError DatagramFrameSink::Place(JointRange range, const BlockWriter& write) {
  for (int attempt = 0; attempt < 2; ++attempt) {
    if (!Open()) return WireError::kBufferFull;
    if (frame_->block_count() == kMaxBlocksPerFrame) {
      Close();
      continue;
    }
    size_t written = 0;
    const WireError err = write(range, frame_->remaining(), written);
    if (err == WireError::kNone && frame_->Commit(written)) return WireError::kNone;
    if (err != WireError::kBufferFull && err != WireError::kNone) return err;
    if (frame_->block_count() == 0) return WireError::kBufferFull;  // does not fit alone
    Close();
  }
  return WireError::kBufferFull;
}

bool DatagramFrameSink::Add(int joints, const BlockWriter& write) {
  const WireError whole = Place(JointRange{}, write);
  if (whole == WireError::kNone) {
    ++blocks_;
    return true;
  }
  if (whole != WireError::kBufferFull || joints < 2) return false;
  // Pieces: the largest range from `first` that fits the open datagram, found by bisection
  // (block bytes grow with the joint count); a piece that fills a datagram closes it. A piece
  // may not cover every joint, hence the first piece's cap at joints - 1.
  int first = 0;
  while (first < joints) {
    if (!Open()) return false;
    if (frame_->block_count() == kMaxBlocksPerFrame) {
      Close();
      continue;
    }
    int lo = 1, hi = joints - first - (first == 0 ? 1 : 0);
    int best = 0;
    while (lo <= hi) {
      const int mid = (lo + hi) / 2;
      size_t written = 0;
      const JointRange range{static_cast<uint16_t>(first), static_cast<uint16_t>(mid)};
      const WireError err = write(range, frame_->remaining(), written);
      if (err == WireError::kNone) {
        best = mid;
        lo = mid + 1;
      } else if (err == WireError::kBufferFull) {
        hi = mid - 1;
      } else {
        return false;
      }
    }
    if (best == 0) {
      if (frame_->block_count() == 0) return false;  // one joint does not fit a datagram
      Close();
      continue;
    }
    const JointRange range{static_cast<uint16_t>(first), static_cast<uint16_t>(best)};
    size_t written = 0;
    if (write(range, frame_->remaining(), written) != WireError::kNone ||
        !frame_->Commit(written)) {
      return false;
    }
    ++pieces_;
    first += best;
    if (first < joints) Close();
  }
  ++blocks_;
  return true;
}

size_t DatagramFrameSink::Finish() {
  Close();
  return pos_;
}

bool NextDatagramRecord(std::span<uint8_t> records, size_t& offset, std::span<uint8_t>& datagram) {
  if (offset + kDatagramRecordHeaderBytes > records.size()) return false;
  const size_t length = records[offset] | (static_cast<size_t>(records[offset + 1]) << 8);
  if (length < kDatagramHeaderBytes || length > kMaxDatagramBytes ||
      offset + kDatagramRecordHeaderBytes + length > records.size()) {
    return false;
  }
  datagram = records.subspan(offset + kDatagramRecordHeaderBytes, length);
  offset += kDatagramRecordHeaderBytes + length;
  return true;
}

size_t TcpFrameBytesBound(size_t block_bytes, size_t blocks) {
  // A message header and a frame header per 255 blocks.
  return block_bytes + (blocks / kMaxBlocksPerFrame + 1) * (kMessageHeaderBytes + 5) + 16;
}

size_t DatagramFrameBytesBound(size_t block_bytes, size_t blocks) {
  // A block that does not fit the open datagram starts a new one, so up to half of each
  // datagram can stay empty; every datagram costs a record, datagram and frame header, and a
  // split block repeats its block header (at most 20 bytes) per piece.
  constexpr size_t kPerDatagram = kDatagramRecordHeaderBytes + kDatagramHeaderBytes + 5 + 20;
  const size_t datagrams = 2 * block_bytes / (kMaxDatagramBytes - kPerDatagram) + blocks + 1;
  return 2 * block_bytes + datagrams * kPerDatagram + 64;
}

}  // namespace posecast::protocol
