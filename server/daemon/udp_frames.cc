#include "server/daemon/udp_frames.h"

#include <cstring>

namespace posecast::daemon {

using protocol::JointRange;
using protocol::WireError;

UdpFramePacker::UdpFramePacker(std::span<uint8_t> out, uint32_t tick, size_t max_datagram)
    : out_(out), tick_(tick), max_datagram_(max_datagram) {}

bool UdpFramePacker::Open() {
  if (frame_) return true;
  const size_t body_at = pos_ + kUdpRecordHeaderBytes + protocol::kDatagramHeaderBytes;
  if (body_at + 16 > out_.size()) return false;
  const size_t body_room = std::min(max_datagram_ - protocol::kDatagramHeaderBytes,
                                    out_.size() - body_at);
  record_start_ = pos_;
  frame_.emplace(out_.subspan(body_at, body_room), tick_);
  return true;
}

void UdpFramePacker::Close() {
  if (!frame_) return;
  const size_t body = frame_->block_count() > 0 ? frame_->Finish() : 0;
  frame_.reset();
  if (body == 0) return;  // nothing in it: the record is not kept
  const size_t datagram = protocol::kDatagramHeaderBytes + body;
  const uint16_t length = static_cast<uint16_t>(datagram);
  out_[record_start_] = static_cast<uint8_t>(length & 0xFF);
  out_[record_start_ + 1] = static_cast<uint8_t>(length >> 8);
  std::memset(out_.data() + record_start_ + kUdpRecordHeaderBytes, 0,
              protocol::kDatagramHeaderBytes);
  pos_ = record_start_ + kUdpRecordHeaderBytes + datagram;
  ++datagrams_;
}

template <class WriteFn>
bool UdpFramePacker::Add(int joints, WriteFn&& write) {
  // Writes `range` into the open datagram, opening a fresh one when it does not fit.
  auto place = [&](JointRange range) -> WireError {
    for (int attempt = 0; attempt < 2; ++attempt) {
      if (!Open()) return WireError::kBufferFull;
      if (frame_->block_count() == protocol::kMaxBlocksPerFrame) {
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
  };
  const WireError whole = place(JointRange{});
  if (whole == WireError::kNone) return true;
  if (whole != WireError::kBufferFull || joints < 2) return false;
  // Pieces: the largest range from `first` that fits the open datagram, found by bisection
  // (block bytes grow with the joint count); a piece that fills a datagram closes it.
  int first = 0;
  while (first < joints) {
    if (!Open()) return false;
    if (frame_->block_count() == protocol::kMaxBlocksPerFrame) {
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
    if (write(range, frame_->remaining(), written) != WireError::kNone || !frame_->Commit(written)) {
      return false;
    }
    ++pieces_;
    first += best;
    if (first < joints) Close();
  }
  return true;
}

bool UdpFramePacker::AddCompact(const protocol::RigCodec& rig, uint32_t entity_id,
                                const protocol::QuantizedPose& current,
                                protocol::Baselines baselines, BlockCache* cache,
                                const BlockKey& key) {
  return Add(rig.num_joints(), [&](JointRange range, std::span<uint8_t> out, size_t& written) {
    if (cache != nullptr && range.first == 0 && range.count == 0) {
      return cache->Write(rig, entity_id, current, baselines, key, out, written);
    }
    return protocol::WriteCompactBlock(rig, entity_id, current, baselines, range, out, written);
  });
}

bool UdpFramePacker::AddRaw(const protocol::RigCodec& rig, uint32_t entity_id,
                            const protocol::PoseInput& in) {
  return Add(rig.num_joints(), [&](JointRange range, std::span<uint8_t> out, size_t& written) {
    return protocol::WriteRawBlock(rig, entity_id, in, range, out, written);
  });
}

size_t UdpFramePacker::Finish() {
  Close();
  return pos_;
}

void MarkUdpTcpRecord(std::span<uint8_t> out, size_t at, size_t bytes) {
  const uint16_t length = static_cast<uint16_t>(kUdpRecordTcpBit | bytes);
  out[at] = static_cast<uint8_t>(length & 0xFF);
  out[at + 1] = static_cast<uint8_t>(length >> 8);
}

bool NextUdpRecord(std::span<uint8_t> slot, size_t& offset, std::span<uint8_t>& datagram,
                   bool* tcp_message) {
  while (true) {
    if (offset + kUdpRecordHeaderBytes > slot.size()) return false;
    const size_t raw = slot[offset] | (static_cast<size_t>(slot[offset + 1]) << 8);
    const bool tcp = (raw & kUdpRecordTcpBit) != 0;
    const size_t length = raw & kMaxUdpTcpRecordBytes;
    if (offset + kUdpRecordHeaderBytes + length > slot.size()) return false;
    if (!tcp && (length < protocol::kDatagramHeaderBytes || length > protocol::kMaxDatagramBytes)) {
      return false;
    }
    datagram = slot.subspan(offset + kUdpRecordHeaderBytes, length);
    offset += kUdpRecordHeaderBytes + length;
    if (tcp && tcp_message == nullptr) continue;
    if (tcp_message != nullptr) *tcp_message = tcp;
    return true;
  }
}

}  // namespace posecast::daemon
