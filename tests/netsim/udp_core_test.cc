// The daemon's UDP rules on simulated time, no sockets (UdpCore, udp_transport.h): cookies,
// address validation before streaming, the amplification bound, and datagrams that must change
// nothing (garbage, unknown cookies, replays, spoofed sources and tokens). Plus the frame packer:
// every datagram within 1200 bytes, oversized blocks split into pieces covering every joint.
#include <gtest/gtest.h>

#include <map>
#include <vector>

#include "protocol/datagram.h"
#include "protocol/frame.h"
#include "server/daemon/rig_asset.h"
#include "protocol/frame_sink.h"
#include "server/daemon/udp_transport.h"

namespace posecast::daemon {
namespace {

using protocol::DatagramType;

struct RecordingSink final : DatagramSink {
  struct Sent {
    UdpEndpoint to;
    std::vector<uint8_t> bytes;
  };
  std::vector<Sent> sent;
  std::map<UdpEndpoint, uint64_t> bytes_to;
  size_t refuse_after = SIZE_MAX;  // a full socket buffer after this many datagrams
  bool SendTo(const UdpEndpoint& to, std::span<const uint8_t> d) override {
    if (sent.size() >= refuse_after) return false;
    sent.push_back({to, {d.begin(), d.end()}});
    bytes_to[to] += d.size();
    return true;
  }
};

UdpEndpoint Ep(const char* ip, uint16_t port) { return {asio::ip::make_address(ip), port}; }

std::vector<uint8_t> BindDatagram(uint64_t session, const protocol::UdpCookie& cookie, uint16_t seq = 0) {
  std::vector<uint8_t> d(protocol::kMinBindBytes);
  protocol::DatagramHeader h;
  h.type = DatagramType::kBind;
  h.sequence = seq;
  protocol::WriteBind({session, cookie}, std::span<uint8_t>(d).subspan(protocol::kDatagramHeaderBytes));
  protocol::SealDatagram(h, d);
  return d;
}

std::vector<uint8_t> FrameAckDatagram(const protocol::UdpCookie& token, uint16_t seq,
                                      std::vector<protocol::FrameAckEntry> acks = {}) {
  std::vector<uint8_t> d(1200);
  protocol::DatagramHeader h;
  h.type = DatagramType::kFrameAck;
  h.sequence = seq;
  protocol::DatagramFrameAck a;
  a.cookie = token;
  a.acks = std::move(acks);
  const size_t n = protocol::WriteFrameAck(a, std::span<uint8_t>(d).subspan(protocol::kDatagramHeaderBytes));
  d.resize(protocol::kDatagramHeaderBytes + n);
  protocol::SealDatagram(h, d);
  return d;
}

// Publishes one slot holding `count` small frame datagrams (records as DatagramFrameSink writes).
void PublishFrames(Outbox& outbox, uint32_t tick, int count) {
  Outbox::Slot* slot = outbox.Acquire(4096);
  size_t pos = 0;
  for (int i = 0; i < count; ++i) {
    const size_t len = protocol::kDatagramHeaderBytes + 5;  // empty frame body
    slot->data[pos] = static_cast<uint8_t>(len);
    slot->data[pos + 1] = 0;
    protocol::FrameBuilder frame(std::span<uint8_t>(slot->data).subspan(pos + 2 + protocol::kDatagramHeaderBytes, 5), tick);
    frame.Finish();
    pos += 2 + len;
  }
  slot->tick_start_ns = 1000 + tick;  // stands in for the tick's start time
  outbox.Publish(slot, pos);
}

protocol::UdpCookie TokenFrom(const RecordingSink::Sent& s) {
  protocol::DatagramHeader h;
  std::span<const uint8_t> payload;
  EXPECT_EQ(protocol::ReadDatagram(s.bytes, h, payload), protocol::WireError::kNone);
  EXPECT_EQ(h.type, DatagramType::kBindAck);
  protocol::DatagramBindAck ack;
  EXPECT_EQ(protocol::ReadBindAck(payload, ack), protocol::WireError::kNone);
  return ack.address_token;
}

constexpr int64_t kSecond = 1'000'000'000;

TEST(UdpCookie, IsBoundToItsSessionAndExpires) {
  UdpKeys keys;
  const protocol::UdpCookie c = keys.IssueCookie(5, 100);
  EXPECT_TRUE(keys.CheckCookie(5, c, 99));
  EXPECT_FALSE(keys.CheckCookie(5, c, 100));  // expired
  EXPECT_FALSE(keys.CheckCookie(6, c, 50));   // another session
  for (size_t i = 0; i < c.size(); ++i) {
    protocol::UdpCookie bad = c;
    bad[i] ^= 1;
    EXPECT_FALSE(keys.CheckCookie(5, bad, 50)) << i;  // every byte is checked (expiry too)
  }
  UdpKeys other;  // another daemon run: another secret
  EXPECT_FALSE(other.CheckCookie(5, c, 50));
  EXPECT_NE(keys.AddressToken(5, Ep("127.0.0.1", 4000)), keys.AddressToken(5, Ep("127.0.0.1", 4001)));
}

struct CoreFixture : ::testing::Test {
  UdpCore core{UdpKeys(), UdpCore::Options{}};
  RecordingSink sink;
  std::shared_ptr<Outbox> outbox = std::make_shared<Outbox>(8, 256);
  protocol::UdpCookie cookie;
  int64_t now = 10 * kSecond;
  void SetUp() override {
    cookie = core.Register(1, now);
    core.SetOutbox(1, outbox);
  }
  void Receive(const UdpEndpoint& from, const std::vector<uint8_t>& d) { core.OnDatagram(from, d, now, sink); }
  // Binds and proves `client`; returns its token.
  protocol::UdpCookie Prove(const UdpEndpoint& client, uint16_t seq = 1) {
    const size_t before = sink.sent.size();
    Receive(client, BindDatagram(1, cookie));
    EXPECT_EQ(sink.sent.size(), before + 1);
    const protocol::UdpCookie token = TokenFrom(sink.sent.back());
    Receive(client, FrameAckDatagram(token, seq));
    EXPECT_TRUE(core.IsProven(1));
    return token;
  }
};

TEST_F(CoreFixture, ASpoofedBindSourceGetsLessThanItSentAndNoFrames) {
  const UdpEndpoint victim = Ep("127.0.0.1", 5555);
  for (int i = 0; i < 20; ++i) Receive(victim, BindDatagram(1, cookie, static_cast<uint16_t>(i)));
  PublishFrames(*outbox, 100, 3);
  core.Flush(now, sink);
  uint64_t received = 0, sent = 0;
  core.Ledger(victim, &received, &sent);
  EXPECT_EQ(received, 20u * protocol::kMinBindBytes);
  EXPECT_EQ(sent, sink.bytes_to[victim]);
  EXPECT_LE(sink.bytes_to[victim], received);  // the amplification bound
  for (const auto& s : sink.sent) {
    EXPECT_LT(s.bytes.size(), protocol::kMinBindBytes);  // each answer smaller than its bind
    EXPECT_EQ(s.bytes[3], static_cast<uint8_t>(DatagramType::kBindAck));  // never a frame
  }
  EXPECT_FALSE(core.IsProven(1));
  EXPECT_EQ(core.counters().frames_unsent.load(), 1u);
}

TEST_F(CoreFixture, FramesFlowOnlyAfterTheAddressTokenComesBackFromThatAddress) {
  const UdpEndpoint client = Ep("127.0.0.1", 4000);
  std::vector<int64_t> slots_sent;  // tick-start-to-wire hook: once per slot, after its datagrams
  core.on_slot_sent = [&](const Outbox::Slot& slot) {
    slots_sent.push_back(slot.tick_start_ns);
    EXPECT_EQ(sink.sent.size(), slots_sent.size() == 1 ? 3u : 5u);
  };
  Prove(client);
  sink.sent.clear();
  PublishFrames(*outbox, 100, 3);
  PublishFrames(*outbox, 101, 2);
  core.Flush(now, sink);
  ASSERT_EQ(sink.sent.size(), 5u);
  EXPECT_EQ(slots_sent, (std::vector<int64_t>{1100, 1101}));
  uint16_t last = 0;
  for (size_t i = 0; i < sink.sent.size(); ++i) {
    const auto& s = sink.sent[i];
    EXPECT_EQ(s.to, client);
    EXPECT_LE(s.bytes.size(), protocol::kMaxDatagramBytes);
    protocol::DatagramHeader h;
    std::span<const uint8_t> payload;
    ASSERT_EQ(protocol::ReadDatagram(s.bytes, h, payload), protocol::WireError::kNone);
    EXPECT_EQ(h.type, DatagramType::kFrame);
    EXPECT_EQ(h.ack, 1);  // the client's frame_ack sequence, piggybacked
    if (i > 0) {
      EXPECT_EQ(static_cast<uint16_t>(h.sequence - last), 1);  // +1 per datagram
    }
    last = h.sequence;
  }
  // Silence: no frame_ack for longer than the timeout stops the stream.
  sink.sent.clear();
  PublishFrames(*outbox, 102, 1);
  core.Flush(now + 4 * kSecond, sink);
  EXPECT_TRUE(sink.sent.empty());
  EXPECT_EQ(slots_sent.size(), 2u);  // nothing went out, so nothing is measured
}

// A socket buffer that fills mid-slot: what went out is counted as sent, the rest as dropped,
// and the next flush starts clean.
TEST_F(CoreFixture, AFullSocketBufferDropsTheRestOfTheBatchAndCountsIt) {
  const UdpEndpoint client = Ep("127.0.0.1", 4000);
  Prove(client);
  sink.sent.clear();
  const uint64_t sent_before = core.counters().datagrams_sent.load();
  sink.refuse_after = 2;
  PublishFrames(*outbox, 100, 40);  // more than one batch
  core.Flush(now, sink);
  EXPECT_EQ(sink.sent.size(), 2u);
  EXPECT_EQ(core.counters().datagrams_sent.load() - sent_before, 2u);
  EXPECT_EQ(core.counters().send_dropped.load(), 38u);
  sink.refuse_after = SIZE_MAX;
  PublishFrames(*outbox, 101, 3);
  core.Flush(now, sink);
  EXPECT_EQ(sink.sent.size(), 5u);
}

// The daemon's socket sends a batch with one sendmmsg: every datagram arrives, in order, intact.
TEST(UdpTransport, ABatchArrivesWholeAndInOrder) {
  asio::io_context io;
  UdpTransport transport(io);
  std::string error;
  ASSERT_TRUE(transport.Open(asio::ip::make_address("127.0.0.1"), 0, &error)) << error;
  asio::ip::udp::socket receiver(io, asio::ip::udp::endpoint(asio::ip::make_address("127.0.0.1"), 0));
  std::vector<std::vector<uint8_t>> datagrams;
  std::vector<std::span<const uint8_t>> spans;
  for (int i = 0; i < 7; ++i) datagrams.emplace_back(static_cast<size_t>(100 + 150 * i), static_cast<uint8_t>(i + 1));
  for (const auto& d : datagrams) spans.emplace_back(d);
  ASSERT_EQ(transport.SendBatch(receiver.local_endpoint(), spans), 7u);
  for (int i = 0; i < 7; ++i) {
    std::array<uint8_t, 2048> in{};
    asio::ip::udp::endpoint from;
    const size_t n = receiver.receive_from(asio::buffer(in), from);
    ASSERT_EQ(n, datagrams[static_cast<size_t>(i)].size()) << i;
    EXPECT_EQ(in[0], static_cast<uint8_t>(i + 1));
    EXPECT_EQ(in[n - 1], static_cast<uint8_t>(i + 1));
    EXPECT_EQ(from.port(), transport.port());
  }
}

// A frame_ack damaged on the way (valid token inside) is refused by its checksum: its acks are
// not taken, so no baseline is believed that the client may not hold.
TEST_F(CoreFixture, ADamagedFrameAckIsRefusedAndItsAcksAreNotTaken) {
  const UdpEndpoint client = Ep("127.0.0.1", 4000);
  const protocol::UdpCookie token = Prove(client);
  std::array<protocol::FrameAckEntry, 8> drained{};
  outbox->DrainAcks(drained);
  std::vector<uint8_t> d = FrameAckDatagram(token, 2, {{7, 100}, {7, 101}});
  d[d.size() - 3] ^= 0x04;  // one bit of the last ack's tick
  Receive(client, d);
  EXPECT_EQ(core.counters().rejected_damaged.load(), 1u);
  EXPECT_EQ(outbox->DrainAcks(drained), 0u);
  d[d.size() - 3] ^= 0x04;  // the same datagram undamaged is taken
  Receive(client, d);
  ASSERT_EQ(outbox->DrainAcks(drained), 2u);
  EXPECT_EQ(drained[1].tick, 101u);
}

TEST_F(CoreFixture, GarbageAndUnknownCookiesGetNoAnswerAndChangeNothing) {
  const UdpEndpoint attacker = Ep("127.0.0.1", 6000);
  std::vector<std::vector<uint8_t>> junk;
  junk.push_back({});
  junk.push_back(std::vector<uint8_t>(11, 0));
  junk.push_back(std::vector<uint8_t>(1300, 0x50));
  std::vector<uint8_t> bad_magic = BindDatagram(1, cookie);
  bad_magic[0] = 'X';
  junk.push_back(bad_magic);
  protocol::UdpCookie wrong = cookie;
  wrong[10] ^= 0x40;
  junk.push_back(BindDatagram(1, wrong));      // forged cookie
  junk.push_back(BindDatagram(2, cookie));     // another (unknown) session
  junk.push_back(FrameAckDatagram(cookie, 3)); // frame_ack from an unbound address
  std::vector<uint8_t> frame_type = FrameAckDatagram(cookie, 4);
  frame_type[3] = static_cast<uint8_t>(DatagramType::kFrame);  // server type from a client
  junk.push_back(frame_type);
  for (const auto& d : junk) Receive(attacker, d);
  EXPECT_TRUE(sink.sent.empty());
  EXPECT_FALSE(core.IsProven(1));
  const UdpCounters& c = core.counters();
  EXPECT_EQ(c.rejected_malformed.load() + c.rejected_unknown.load(), junk.size());
  // An expired cookie is refused too.
  now += 61 * kSecond;
  Receive(Ep("127.0.0.1", 4000), BindDatagram(1, cookie));
  EXPECT_TRUE(sink.sent.empty());
}

TEST_F(CoreFixture, ReplayedAndSpoofedDatagramsChangeNothing) {
  const UdpEndpoint client = Ep("127.0.0.1", 4000);
  const protocol::UdpCookie token = Prove(client, 1);
  std::vector<protocol::FrameAckEntry> drained(64);
  outbox->DrainAcks(drained);
  const std::vector<uint8_t> ack = FrameAckDatagram(token, 2, {{7, 100}, {7, 101}});
  Receive(client, ack);
  EXPECT_EQ(outbox->DrainAcks(drained), 2u);
  Receive(client, ack);  // replayed
  EXPECT_EQ(outbox->DrainAcks(drained), 0u);
  EXPECT_EQ(core.counters().rejected_replay.load(), 1u);
  // Spoofed: the right token from another port, and a wrong token from the right address.
  Receive(Ep("127.0.0.1", 4001), FrameAckDatagram(token, 3, {{7, 102}}));
  protocol::UdpCookie bad = token;
  bad[0] ^= 1;
  Receive(client, FrameAckDatagram(bad, 4, {{7, 103}}));
  EXPECT_EQ(outbox->DrainAcks(drained), 0u);
  // A bind replayed from another source (valid cookie): that address is only a candidate;
  // frames still go to the proven client.
  const UdpEndpoint other = Ep("127.0.0.1", 7000);
  Receive(other, BindDatagram(1, cookie));
  sink.sent.clear();
  PublishFrames(*outbox, 200, 1);
  core.Flush(now, sink);
  ASSERT_EQ(sink.sent.size(), 1u);
  EXPECT_EQ(sink.sent[0].to, client);
  UdpEndpoint proven;
  ASSERT_TRUE(core.IsProven(1, &proven));
  EXPECT_EQ(proven, client);
  // The later acks from the client still count (the window moved on correctly).
  Receive(client, FrameAckDatagram(token, 5, {{7, 104}}));
  EXPECT_EQ(outbox->DrainAcks(drained), 1u);
}

TEST(SequenceWindow, RefusesDuplicatesAndOldOnesAndOneForgedJump) {
  protocol::SequenceWindow w;
  EXPECT_TRUE(w.Accept(65530));
  EXPECT_TRUE(w.Accept(65533));
  EXPECT_TRUE(w.Accept(2));  // wraps
  EXPECT_FALSE(w.Accept(2));
  EXPECT_TRUE(w.Accept(65531));  // late but new
  EXPECT_FALSE(w.Accept(65531));
  EXPECT_EQ(w.newest(), 2);
  EXPECT_EQ(w.ack_bits() & 0x7u, 0u);  // 1, 0, 65535 not received
  EXPECT_EQ(w.ack_bits() & (1u << 3), 0u);  // 65534 not received
  EXPECT_NE(w.ack_bits() & (1u << 4), 0u);  // 65533 received
  uint16_t s = 2;
  for (int i = 0; i < 70; ++i) EXPECT_TRUE(w.Accept(++s));
  EXPECT_FALSE(w.Accept(static_cast<uint16_t>(s - 65)));  // older than the window
  EXPECT_FALSE(w.Accept(static_cast<uint16_t>(s + 5000)));  // a lone far jump is refused
  EXPECT_TRUE(w.Accept(static_cast<uint16_t>(s + 1)));      // the real ones go on
  EXPECT_FALSE(w.Accept(static_cast<uint16_t>(s + 9000)));
  EXPECT_TRUE(w.Accept(static_cast<uint16_t>(s + 9001)));   // confirmed by its successor
}

}  // namespace
}  // namespace posecast::daemon
