// The socket side on 127.0.0.1: the latest-value slot between two threads, a receiver thread
// publishing what a sender socket sent, and a sender thread whose datagrams arrive whole.
#include <gtest/gtest.h>
#include <lo/lo.h>

#include <chrono>
#include <thread>

#include "server/daemon/rig_asset.h"
#include "server/vmc/latest_value.h"
#include "server/vmc/vmc_link.h"

namespace posecast::vmc {
namespace {

int64_t Now() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

TEST(VmcLatestValue, KeepsTheNewestAndCountsTheReplaced) {
  LatestValue<int> slot(0);
  EXPECT_EQ(slot.Take(), nullptr);
  EXPECT_EQ(slot.front(), 0);
  slot.back() = 1;
  slot.Publish();
  slot.back() = 2;
  slot.Publish();  // 1 was never taken
  const int* v = slot.Take();
  ASSERT_NE(v, nullptr);
  EXPECT_EQ(*v, 2);
  EXPECT_EQ(slot.Take(), nullptr);
  EXPECT_EQ(slot.front(), 2);
  EXPECT_EQ(slot.replaced(), 1u);
  EXPECT_EQ(slot.published(), 2u);
}

// Two threads: the consumer only ever sees whole values, in increasing order.
TEST(VmcLatestValue, ConsumerSeesWholeValuesInOrder) {
  struct Pair {
    int64_t a = 0, b = 0;
  };
  LatestValue<Pair> slot(Pair{});
  constexpr int64_t kCount = 200000;
  std::thread producer([&] {
    for (int64_t i = 1; i <= kCount; ++i) {
      slot.back() = Pair{i, -i};
      slot.Publish();
    }
  });
  int64_t last = 0;
  while (last < kCount) {
    if (const Pair* p = slot.Take()) {
      ASSERT_EQ(p->a, -p->b);
      ASSERT_GT(p->a, last);
      last = p->a;
    }
  }
  producer.join();
}

TEST(VmcLink, AReceiverThreadPublishesWhatArrives) {
  std::string error;
  auto socket = UdpSocket::Bind("127.0.0.1", 0, &error);
  ASSERT_NE(socket, nullptr) << error;
  const uint16_t port = socket->local_port();
  ASSERT_NE(port, 0);
  MarionetteReceiver receiver(std::move(socket), MarionetteDecoder({}, SourceFilter(), nullptr),
                              Now);
  receiver.Start();
  auto sender = UdpSocket::Connect("127.0.0.1", port, &error);
  ASSERT_NE(sender, nullptr) << error;
  lo_message m = lo_message_new();
  lo_message_add(m, "sfffffff", "Head", 0.0f, 0.0f, 0.0f, 0.0f, 0.7071068f, 0.0f, 0.7071068f);
  size_t size = 0;
  void* bytes = lo_message_serialise(m, "/VMC/Ext/Bone/Pos", nullptr, &size);
  std::vector<uint8_t> datagram(static_cast<uint8_t*>(bytes), static_cast<uint8_t*>(bytes) + size);
  free(bytes);
  lo_message_free(m);
  const int64_t sent = Now();
  bool seen = false;
  for (int i = 0; i < 200 && !seen; ++i) {
    ASSERT_TRUE(sender->Send(datagram));
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    const MarionetteInput& in = receiver.Latest();
    seen = in.pose.present[FindHumanBone("Head")];
    if (seen) {
      EXPECT_GE(in.received_ns[FindHumanBone("Head")], sent);
      EXPECT_NEAR(in.pose.bones[FindHumanBone("Head")].rotation.y, -0.7071068f,
                  1e-6f);  // glTF frame
    }
  }
  EXPECT_TRUE(seen);
  receiver.Stop();
  EXPECT_GE(receiver.counters().datagrams, 1u);
  EXPECT_EQ(receiver.counters().refused, 0u);
}

TEST(VmcLink, ASenderThreadSendsEveryPublishedFrameWhole) {
  std::string error;
  const auto asset = daemon::LoadRigAsset("default", "default", &error);
  ASSERT_NE(asset, nullptr) << error;
  HumanoidRig rig;
  ASSERT_TRUE(HumanoidRig::Build(asset->rig->skeleton, DefaultCharacterMap(asset->rig->skeleton),
                                 &rig, &error));
  auto listener = UdpSocket::Bind("127.0.0.1", 0, &error);
  ASSERT_NE(listener, nullptr) << error;
  auto out = UdpSocket::Connect("127.0.0.1", listener->local_port(), &error);
  ASSERT_NE(out, nullptr) << error;
  PerformerSender sender(std::move(out), std::make_unique<Performer>(rig, asset->morph_names));
  sender.Start();
  for (int tick = 0; tick < 5; ++tick) {
    PerformerFrame& f = sender.back();
    std::copy(asset->rig->skeleton.rest_pose.begin(), asset->rig->skeleton.rest_pose.end(),
              f.local.begin());
    f.tick = tick;
    sender.Publish();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::vector<uint8_t> buffer(65536);
  int bones = 0, applies = 0, datagrams = 0;
  SourceAddress from;
  for (int n; (n = listener->Receive(buffer, &from, 200)) >= 0;) {
    ++datagrams;
    EXPECT_LE(n, static_cast<int>(kMaxDatagramBytes));
    const ParseStats s = ParseDatagram(
        std::span<const uint8_t>(buffer.data(), static_cast<size_t>(n)), [&](const VmcMessage& m) {
          bones += m.kind == VmcMessage::Kind::kBonePos;
          applies += m.kind == VmcMessage::Kind::kBlendApply;
        });
    EXPECT_EQ(s.malformed, 0);
  }
  sender.Stop();
  EXPECT_TRUE(from.loopback());
  EXPECT_EQ(applies, static_cast<int>(sender.counters().frames.load()));
  EXPECT_EQ(bones, 22 * applies);
  EXPECT_EQ(datagrams, static_cast<int>(sender.counters().datagrams.load()));
  EXPECT_GE(applies, 4);  // every frame, unless two were published before the thread woke
  EXPECT_EQ(sender.counters().send_errors.load(), 0u);
}

}  // namespace
}  // namespace posecast::vmc
