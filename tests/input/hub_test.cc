// InputHub with the fake backend: devices appear, vanish mid-read and return; garbage is
// dropped; the consumer never blocks.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "server/input/fake_source.h"
#include "server/input/input_hub.h"

namespace posecast::input {
namespace {

// A minimal game pad (synthetic): report ID 1, X and Y 8 bit, 8 buttons.
const std::vector<uint8_t> kDescriptor = {
    0x05, 0x01, 0x09, 0x05, 0xa1, 0x01, 0x85, 0x01, 0x09, 0x30, 0x09, 0x31, 0x15, 0x00,
    0x26, 0xff, 0x00, 0x75, 0x08, 0x95, 0x02, 0x81, 0x02, 0x05, 0x09, 0x19, 0x01, 0x29,
    0x08, 0x15, 0x00, 0x25, 0x01, 0x75, 0x01, 0x95, 0x08, 0x81, 0x02, 0xc0};

DeviceInfo Pad(const std::string& path, uint16_t pid = 0x0001, const std::string& serial = "") {
  DeviceInfo d;
  d.path = path;
  d.vendor_id = 0x1234;
  d.product_id = pid;
  d.serial = serial;
  d.bus = DeviceBus::kUsb;
  return d;
}

PadMappingSet Mappings() {
  PadMappingSet set;
  std::string error;
  EXPECT_TRUE(
      ParsePadMappings("[[pad]]\nprotocol = \"hid\"\nleftx = \"x\"\nlefty = \"y\"\n"
                       "a = \"b1\"\nb = \"b2\"\n",
                       "test", set, error))
      << error;
  return set;
}

struct Fixture {
  PadMappingSet mappings = Mappings();
  FakeDeviceSource* fake = nullptr;
  std::vector<std::string> log;
  std::mutex log_mutex;
  std::unique_ptr<InputHub> hub;

  explicit Fixture(int max_bad = 32) {
    auto source = std::make_unique<FakeDeviceSource>();
    fake = source.get();
    std::vector<std::unique_ptr<DeviceSource>> sources;
    sources.push_back(std::move(source));
    HubOptions options;
    options.scan_interval_ms = 10;
    options.read_timeout_ms = 5;
    options.max_bad_reports = max_bad;
    options.retry_after_ms = 100;
    options.mappings = &mappings;
    options.log = [this](std::string_view m) {
      std::lock_guard lock(log_mutex);
      log.emplace_back(m);
    };
    hub = std::make_unique<InputHub>(std::move(sources), options);
  }
  bool Logged(std::string_view needle) {
    std::lock_guard lock(log_mutex);
    for (const std::string& m : log) {
      if (m.find(needle) != std::string::npos) return true;
    }
    return false;
  }
};

// Polls (like a tick would) until `done` or ~5 s.
template <typename Fn>
bool WaitFor(Fn&& done) {
  for (int i = 0; i < 1000; ++i) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

TEST(InputHub, DeviceVanishesAndReturnsWithoutRestart) {
  Fixture f;
  const int slot = f.hub->AddSlot(DeviceSelector{});
  f.hub->Start();
  PadSnapshot s;
  ASSERT_TRUE(f.hub->Latest(slot, s));
  EXPECT_FALSE(s.connected);  // nothing plugged: the hub runs without a controller

  f.fake->Plug(Pad("fake:1"), kDescriptor);
  ASSERT_TRUE(WaitFor([&] { return f.fake->IsOpen("fake:1"); }));
  ASSERT_TRUE(f.fake->Send("fake:1", {0x01, 0xff, 0x00, 0x01}));
  ASSERT_TRUE(WaitFor([&] { return f.hub->Latest(slot, s) && s.reports == 1; }));
  EXPECT_TRUE(s.connected);
  EXPECT_EQ(s.generation, 1u);
  EXPECT_FLOAT_EQ(s.pad.axis(PadAxis::kLeftX), 1.0f);
  EXPECT_FLOAT_EQ(s.pad.axis(PadAxis::kLeftY), -1.0f);
  EXPECT_TRUE(s.pad.pressed(PadButton::kA));
  ASSERT_NE(s.FindRaw("x"), nullptr);
  EXPECT_EQ(s.FindRaw("x")->raw, 255);
  EXPECT_EQ(s.raw_buttons_lo, 1u);

  // Vanishes mid-read.
  f.fake->Unplug("fake:1");
  ASSERT_TRUE(WaitFor([&] { return f.hub->Latest(slot, s) && !s.connected; }));
  EXPECT_TRUE(f.Logged("device gone: fake:1"));

  // Returns: picked up by the next scan, new generation, fresh state.
  f.fake->Plug(Pad("fake:1"), kDescriptor);
  ASSERT_TRUE(WaitFor([&] { return f.fake->IsOpen("fake:1"); }));
  ASSERT_TRUE(f.fake->Send("fake:1", {0x01, 0x80, 0x80, 0x02}));
  ASSERT_TRUE(WaitFor([&] { return f.hub->Latest(slot, s) && s.connected && s.reports == 1; }));
  EXPECT_EQ(s.generation, 2u);
  EXPECT_TRUE(s.pad.pressed(PadButton::kB));
  EXPECT_FALSE(s.pad.pressed(PadButton::kA));
  EXPECT_EQ(f.fake->OpenCount("fake:1"), 2);

  // A read failure without unplugging (device died mid-read) is survived the same way.
  f.fake->FailNextRead("fake:1");
  ASSERT_TRUE(
      WaitFor([&] { return f.fake->OpenCount("fake:1") == 3 && f.fake->IsOpen("fake:1"); }));
  ASSERT_TRUE(WaitFor([&] { return f.hub->Latest(slot, s) && s.connected && s.generation == 3; }));
  f.hub->Stop();
}

TEST(InputHub, GarbageDeviceIsDroppedAndRetriedLater) {
  Fixture f(/*max_bad=*/4);
  const int slot = f.hub->AddSlot(DeviceSelector{});
  f.hub->Start();
  f.fake->Plug(Pad("fake:g"), kDescriptor);
  ASSERT_TRUE(WaitFor([&] { return f.fake->IsOpen("fake:g"); }));
  for (int i = 0; i < 4; ++i) f.fake->Send("fake:g", {0x09, 0x01});  // unknown report ID
  ASSERT_TRUE(WaitFor([&] { return f.Logged("undecodable reports in a row"); }));
  PadSnapshot s;
  ASSERT_TRUE(WaitFor([&] { return f.hub->Latest(slot, s) && !s.connected; }));
  EXPECT_TRUE(f.Logged("unknown input report id 0x09"));
  // After retry_after_ms it is tried again, and now behaves.
  ASSERT_TRUE(
      WaitFor([&] { return f.fake->OpenCount("fake:g") == 2 && f.fake->IsOpen("fake:g"); }));
  f.fake->Send("fake:g", {0x01, 0x00, 0x00, 0x00});
  ASSERT_TRUE(WaitFor([&] { return f.hub->Latest(slot, s) && s.reports == 1; }));
  f.hub->Stop();
}

TEST(InputHub, BadDescriptorIsLoggedNotFatal) {
  Fixture f;
  const int slot = f.hub->AddSlot(DeviceSelector{});
  f.hub->Start();
  f.fake->Plug(Pad("fake:bad"), {0x05});  // truncated item
  ASSERT_TRUE(WaitFor([&] { return f.Logged("dropping fake:bad"); }));
  PadSnapshot s;
  EXPECT_TRUE(f.hub->Latest(slot, s));
  EXPECT_FALSE(s.connected);
  f.hub->Stop();
}

TEST(InputHub, SlotsSelectByVidPidAndSerial) {
  Fixture f;
  DeviceSelector by_pid, by_serial;
  std::string error;
  ASSERT_TRUE(DeviceSelector::Parse("1234:0002", by_pid, error)) << error;
  ASSERT_TRUE(DeviceSelector::Parse("serial=B", by_serial, error)) << error;
  const int slot_pid = f.hub->AddSlot(by_pid);
  const int slot_serial = f.hub->AddSlot(by_serial);
  f.fake->Plug(Pad("fake:a", 0x0001, "A"), kDescriptor);
  f.fake->Plug(Pad("fake:b", 0x0001, "B"), kDescriptor);
  f.fake->Plug(Pad("fake:c", 0x0002, "C"), kDescriptor);
  f.hub->Start();
  ASSERT_TRUE(WaitFor([&] {
    return !f.hub->SlotDevice(slot_pid).empty() && !f.hub->SlotDevice(slot_serial).empty();
  }));
  EXPECT_EQ(f.hub->SlotDevice(slot_pid), "fake:c");
  EXPECT_EQ(f.hub->SlotDevice(slot_serial), "fake:b");
  EXPECT_FALSE(f.fake->IsOpen("fake:a"));
  f.hub->Stop();
  EXPECT_FALSE(f.fake->IsOpen("fake:b"));
}

TEST(InputHub, SwitchProGetsItsHandshake) {
  Fixture f;
  const int slot = f.hub->AddSlot(DeviceSelector{});
  DeviceInfo pro = Pad("fake:pro");
  pro.vendor_id = 0x057e;
  pro.product_id = 0x2009;
  f.fake->Plug(pro, {});  // its own decoder: the (lying) descriptor is not needed
  f.hub->Start();
  ASSERT_TRUE(WaitFor([&] { return !f.fake->Written("fake:pro").empty(); }));
  EXPECT_EQ(f.fake->Written("fake:pro")[0], (Packet{0x80, 0x01}));
  f.fake->Send("fake:pro", {0x81, 0x01, 0x00, 0x03});
  ASSERT_TRUE(WaitFor([&] { return f.fake->Written("fake:pro").size() >= 2; }));
  EXPECT_EQ(f.fake->Written("fake:pro")[1], (Packet{0x80, 0x02}));
  std::vector<uint8_t> full(64, 0);
  full[0] = 0x30;
  full[3] = 0x08;  // A
  f.fake->Send("fake:pro", full);
  PadSnapshot s;
  ASSERT_TRUE(WaitFor([&] { return f.hub->Latest(slot, s) && s.reports == 1; }));
  EXPECT_EQ(s.raw_buttons_lo, 1u << 3);
  f.hub->Stop();
}

TEST(DeviceSelector, ParsesEveryForm) {
  DeviceSelector s;
  std::string error;
  ASSERT_TRUE(DeviceSelector::Parse("054c:05c4:XYZ", s, error));
  EXPECT_EQ(*s.vendor_id, 0x054c);
  EXPECT_EQ(*s.product_id, 0x05c4);
  EXPECT_EQ(s.serial, "XYZ");
  ASSERT_TRUE(DeviceSelector::Parse("/dev/hidraw3", s, error));
  EXPECT_EQ(s.path, "/dev/hidraw3");
  ASSERT_TRUE(DeviceSelector::Parse("", s, error));
  EXPECT_TRUE(s.Matches(Pad("x")));
  EXPECT_FALSE(DeviceSelector::Parse("sony", s, error));
  EXPECT_NE(error.find("sony"), std::string::npos);
}

}  // namespace
}  // namespace posecast::input
