// Controller bindings (server/daemon/bindings.h, puppet.h): the config syntax and its load
// errors with their line, resolution against the default graph and rig, shaping and edge
// behaviour on a real GraphInstance, allocation-free application, and the replay source's
// pacing.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <thread>

#include "anim/graph/default_graph.h"
#include "anim/graph/graph_rig.h"
#include "server/daemon/clock.h"
#include "server/daemon/config.h"
#include "server/daemon/engine.h"
#include "server/daemon/puppet.h"
#include "server/input/fake_source.h"
#include "server/input/recordings.h"
#include "server/input/replay_source.h"
#include "test_files.h"
#include "test_support.h"
#include "tests/support/alloc_counter.h"

namespace posecast::daemon {
namespace {

std::shared_ptr<const graph::GraphDef> DefaultGraph() {
  static const std::shared_ptr<const graph::GraphDef> def = [] {
    graph::LoadResult r = graph::LoadGraphWithRig(graph::DefaultGraphToml(), "default",
                                                  std::filesystem::current_path(), "");
    EXPECT_NE(r.graph, nullptr);
    return r.graph;
  }();
  return def;
}

std::vector<std::string> Problems(const char* text) {
  return ParseConfig(text, "cfg.toml", ".").problems;
}

std::string Joined(const std::vector<std::string>& v) {
  std::string all;
  for (const auto& s : v) all += s + "\n";
  return all;
}

TEST(Bindings, EveryKindParses) {
  const char* text = R"(
[[entities]]
id = "demo"
controller = "045e:0b13"
record = true
[[entities.bindings]]
axis = "lefty"
param = "speed"
deadzone = 0.2
exponent = 2
smoothing = 0.05
invert = true
range = [-8.0, 8.0]
[[entities.bindings]]
button = "a"
param = "wave"
[[entities.bindings]]
button = "button.11"
param = "speed"
pressed = 6.0
released = 1.0
[[entities.bindings]]
axes = ["rightx", "righty"]
joint = "head"
yaw = 70
pitch = 35
weight = 0.5
space = "model"
[[entities.bindings]]
axes = ["usage.rx", "usage.ry"]
target = "look"
origin = [0.0, 1.6, 0.5]
offset = [0.4, 0.3]
)";
  const ConfigResult r = ParseConfig(text, "cfg.toml", ".");
  ASSERT_TRUE(r.config) << Joined(r.problems);
  const EntityInputConfig& in = r.config->entities.at(0).input;
  EXPECT_EQ(in.controller, "045e:0b13");
  EXPECT_TRUE(in.record);
  ASSERT_EQ(in.bindings.size(), 5u);
  EXPECT_EQ(in.bindings[0].kind, BindingConfig::Kind::kAxis);
  EXPECT_FLOAT_EQ(in.bindings[0].deadzone, 0.2f);
  EXPECT_TRUE(in.bindings[0].invert);
  EXPECT_TRUE(in.bindings[0].has_range);
  EXPECT_EQ(in.bindings[1].kind, BindingConfig::Kind::kButton);
  EXPECT_EQ(in.bindings[2].control.kind, ControlRef::Kind::kRawButton);
  EXPECT_EQ(in.bindings[2].control.index, 11);
  EXPECT_FLOAT_EQ(in.bindings[2].pressed, 6.0f);
  EXPECT_EQ(in.bindings[3].kind, BindingConfig::Kind::kJoint);
  EXPECT_TRUE(in.bindings[3].model_space);
  EXPECT_EQ(in.bindings[4].kind, BindingConfig::Kind::kTarget);
  EXPECT_EQ(in.bindings[4].axes[0].kind, ControlRef::Kind::kUsage);
  EXPECT_EQ(in.bindings[4].axes[1].name, "ry");
  // The place of each binding (for later errors) names its line.
  EXPECT_EQ(in.bindings[1].where, "line 14: entities[0].bindings[1]");
}

TEST(Bindings, SyntaxErrorsNameTheLineAndKey) {
  struct Case {
    const char* binding;
    const char* expect;
  } cases[] = {
      {"axis = \"leftz\"\nparam = \"speed\"",
       "line 4: entities[0].bindings[0].axis: unknown control 'leftz'"},
      {"axis = \"a\"\nparam = \"speed\"", "entities[0].bindings[0].axis: is a button, not an axis"},
      {"button = \"leftx\"\nparam = \"wave\"", "bindings[0].button: is an axis, not a button"},
      {"axis = \"leftx\"\nbutton = \"a\"\nparam = \"speed\"",
       "line 3: entities[0].bindings[0]: needs exactly one of axis, button or axes"},
      {"axis = \"leftx\"", "needs exactly one of param, joint or target"},
      {"axis = \"leftx\"\njoint = \"head\"", "drives a param"},
      {"axes = [\"leftx\"]\njoint = \"head\"", "bindings[0].axes: expected two axis names"},
      {"axis = \"leftx\"\nparam = \"speed\"\ndeadzone = 2.0",
       "line 6: entities[0].bindings[0].deadzone: must be a number in [0, 0.95]"},
      {"axis = \"leftx\"\nparam = \"speed\"\npressed = 1.0",
       "bindings[0].pressed: not a key of this kind of binding"},
      {"axis = \"leftx\"\nparam = \"speed\"\ncolour = 1", "bindings[0].colour: unknown key"},
      {"button = \"button.40\"\nparam = \"wave\"", "button numbers are 1..32"},
      {"button = \"hat.north\"\nparam = \"wave\"", "hat directions are up, right, down, left"},
      {"axes = [\"leftx\", \"lefty\"]\njoint = \"head\"\nspace = \"world\"",
       "space: expected \"local\" or \"model\""},
  };
  for (const Case& c : cases) {
    const std::string text =
        std::string("[[entities]]\nid = \"demo\"\n[[entities.bindings]]\n") + c.binding + "\n";
    const std::vector<std::string> problems = Problems(text.c_str());
    ASSERT_FALSE(problems.empty()) << c.binding;
    EXPECT_NE(Joined(problems).find(c.expect), std::string::npos)
        << c.binding << "\n-> " << Joined(problems);
    EXPECT_EQ(problems.front().rfind("cfg.toml: ", 0), 0u) << problems.front();
  }
  EXPECT_NE(Joined(Problems("[[entities]]\nid = \"d\"\ncontroller = \"zz:qq\"\n"))
                .find("cfg.toml: line 3: entities[0].controller"),
            std::string::npos);
}

std::vector<std::string> ResolveProblems(const char* bindings) {
  const std::string text = std::string("[[entities]]\nid = \"demo\"\n") + bindings;
  const ConfigResult r = ParseConfig(text, "cfg.toml", ".");
  EXPECT_TRUE(r.config) << Joined(r.problems);
  if (!r.config) return {"(syntax)"};
  graph::GraphInstance probe(DefaultGraph());
  std::vector<ResolvedBinding> out;
  std::vector<std::string> problems;
  const bool ok = ResolveBindings(r.config->entities[0].input, *DefaultGraph(), probe, "cfg.toml",
                                  &out, &problems);
  EXPECT_EQ(ok, problems.empty());
  return problems;
}

TEST(Bindings, GraphErrorsNameTheLineAndKey) {
  EXPECT_EQ(Joined(ResolveProblems("[[entities.bindings]]\naxis = \"leftx\"\nparam = \"sped\"\n")),
            "cfg.toml: line 3: entities[0].bindings[0].param: unknown parameter 'sped'\n");
  EXPECT_NE(Joined(ResolveProblems("[[entities.bindings]]\naxis = \"leftx\"\nparam = \"wave\"\n"))
                .find("line 3: entities[0].bindings[0].param: an axis drives a float or int "
                      "parameter; 'wave' is trigger"),
            std::string::npos);
  EXPECT_NE(Joined(ResolveProblems(
                       "[[entities.bindings]]\nbutton = \"a\"\nparam = \"speed\"\n"
                       "[[entities.bindings]]\naxes = [\"rightx\", \"righty\"]\njoint = \"hed\"\n"))
                .find("cfg.toml: line 6: entities[0].bindings[1].joint: unknown joint 'hed'"),
            std::string::npos);
  EXPECT_NE(
      Joined(ResolveProblems(
                 "[[entities.bindings]]\naxes = [\"rightx\", \"righty\"]\ntarget = \"nowhere\"\n"))
          .find("line 3: entities[0].bindings[0].target: "),
      std::string::npos);
  EXPECT_TRUE(ResolveProblems("[[entities.bindings]]\naxis = \"lefty\"\nparam = \"speed\"\n"
                              "[[entities.bindings]]\nbutton = \"a\"\nparam = \"wave\"\n"
                              "[[entities.bindings]]\naxes = [\"rightx\", \"righty\"]\n"
                              "joint = \"head\"\n")
                  .empty());
}

struct Rig {
  std::vector<ResolvedBinding> bindings;
  graph::GraphInstance instance{DefaultGraph()};
  explicit Rig(const char* text) {
    const ConfigResult r =
        ParseConfig(std::string("[[entities]]\nid = \"demo\"\n") + text, "cfg.toml", ".");
    EXPECT_TRUE(r.config) << Joined(r.problems);
    std::vector<std::string> problems;
    EXPECT_TRUE(ResolveBindings(r.config->entities[0].input, *DefaultGraph(), instance, "cfg.toml",
                                &bindings, &problems))
        << Joined(problems);
  }
  void Apply(const input::PadSnapshot& pad) {
    ApplyBindings(bindings, pad, 1.0f / 60.0f, instance, nullptr, 0);
  }
  float speed() { return instance.param_value(DefaultGraph()->FindParam("speed")).x; }
};

input::PadSnapshot Pad(float lefty = 0.0f, uint32_t buttons = 0) {
  input::PadSnapshot p;
  p.connected = true;
  p.pad.axes[static_cast<size_t>(input::PadAxis::kLeftY)] = lefty;
  p.pad.buttons = buttons;
  return p;
}

TEST(Bindings, AxisShapingDeadzoneInvertExponentRange) {
  Rig rig(
      "[[entities.bindings]]\naxis = \"lefty\"\nparam = \"speed\"\ninvert = true\n"
      "deadzone = 0.2\nexponent = 2.0\nrange = [-8.0, 8.0]\n");
  // Speed is clamped to the graph's [0, 8]; Tick() makes the set value current.
  auto at = [&](float lefty) {
    rig.Apply(Pad(lefty));
    rig.instance.Tick();
    return rig.speed();
  };
  EXPECT_FLOAT_EQ(at(0.0f), 0.0f);
  EXPECT_FLOAT_EQ(at(-0.15f), 0.0f);  // inside the deadzone
  EXPECT_FLOAT_EQ(at(-1.0f), 8.0f);   // stick fully up (HID -1), inverted
  // Half way between deadzone and full: ((0.6 - 0.2) / 0.8)^2 = 0.25 -> -8 + 16 * 0.625 = 2.
  EXPECT_NEAR(at(-0.6f), 2.0f, 1e-5f);
  EXPECT_FLOAT_EQ(at(1.0f), 0.0f);  // pulled back: -8, clamped to the range
}

TEST(Bindings, AxisSmoothingConvergesOverTime) {
  Rig rig(
      "[[entities.bindings]]\naxis = \"lefty\"\nparam = \"speed\"\ninvert = true\n"
      "deadzone = 0.0\nsmoothing = 0.1\nrange = [0.0, 8.0]\n");
  // Rest maps to the middle (4); full up approaches 8 with a 0.1 s time constant.
  rig.Apply(Pad(-1.0f));
  rig.instance.Tick();
  const float first = rig.speed();
  EXPECT_GT(first, 4.0f);
  EXPECT_LT(first, 5.0f);
  for (int i = 0; i < 60; ++i) {
    rig.Apply(Pad(-1.0f));
    rig.instance.Tick();
  }
  EXPECT_NEAR(rig.speed(), 8.0f, 1e-3f);
}

TEST(Bindings, ButtonsFireOnPressEdgeAndHoldValues) {
  const uint32_t a = 1u << static_cast<unsigned>(input::PadButton::kA);
  Rig rig(
      "[[entities.bindings]]\nbutton = \"a\"\nparam = \"wave\"\n"
      "[[entities.bindings]]\nbutton = \"button.11\"\nparam = \"speed\"\npressed = 6.0\n");
  const int wave = DefaultGraph()->FindParam("wave");
  rig.Apply(Pad(0, 0));
  EXPECT_FALSE(rig.instance.trigger_pending(wave));
  rig.Apply(Pad(0, a));
  EXPECT_TRUE(rig.instance.trigger_pending(wave));
  rig.instance.Tick();
  for (int i = 0; i < 40; ++i) rig.instance.Tick();  // ttl 30: expires
  ASSERT_FALSE(rig.instance.trigger_pending(wave));
  rig.Apply(Pad(0, a));  // still held: no new edge
  EXPECT_FALSE(rig.instance.trigger_pending(wave));
  // Raw button 11 -> 6 while held, 0 when released.
  input::PadSnapshot p = Pad();
  p.raw_buttons_lo = 1u << 10;
  rig.Apply(p);
  rig.instance.Tick();
  EXPECT_FLOAT_EQ(rig.speed(), 6.0f);
  rig.Apply(Pad());
  rig.instance.Tick();
  EXPECT_FLOAT_EQ(rig.speed(), 0.0f);
}

TEST(Bindings, HatAndUsageControls) {
  Rig rig(
      "[[entities.bindings]]\naxis = \"usage.z\"\nparam = \"speed\"\nrange = [0.0, 8.0]\n"
      "deadzone = 0.0\n"
      "[[entities.bindings]]\nbutton = \"hat.right\"\nparam = \"speed\"\npressed = 3.0\n");
  // Bindings write in order and only on change: the absent usage reads 0 -> 4 (the middle of
  // its range), then the hat writes 3.
  input::PadSnapshot p = Pad();
  p.hats[0] = 1;  // up-right counts as right
  rig.Apply(p);
  rig.instance.Tick();
  EXPECT_FLOAT_EQ(rig.speed(), 3.0f);
  // A usage that appears: z at +0.5 -> 6 (its binding changed, the hat's did not).
  std::snprintf(p.raw[0].name, sizeof p.raw[0].name, "z");
  p.raw[0].axis = 0.5f;
  p.raw[0].is_axis = true;
  p.raw_count = 1;
  rig.Apply(p);
  rig.instance.Tick();
  EXPECT_FLOAT_EQ(rig.speed(), 6.0f);
}

TEST(Bindings, JointOverrideSetWhileConnectedClearedOnDisconnect) {
  Rig rig(
      "[[entities.bindings]]\naxes = [\"rightx\", \"righty\"]\njoint = \"head\"\n"
      "yaw = 60\npitch = 30\nweight = 1.0\ndeadzone = 0.0\n");
  int head = -1;
  const auto& names = DefaultGraph()->rig->skeleton.names;
  for (size_t s = 0; s < names.size(); ++s) {
    if (names[s] == "head") head = static_cast<int>(s);
  }
  ASSERT_GE(head, 0);
  input::PadSnapshot p = Pad();
  p.pad.axes[static_cast<size_t>(input::PadAxis::kRightX)] = 1.0f;
  rig.Apply(p);
  EXPECT_TRUE(rig.instance.has_joint_override(head));
  rig.instance.Tick();
  const glm::quat turned = rig.instance.local_pose()[static_cast<size_t>(head)].rotation;
  const glm::quat rest =
      DefaultGraph()->rig->skeleton.rest_pose[static_cast<size_t>(head)].rotation;
  // 60 degrees of yaw away from the rest rotation.
  const float angle = glm::degrees(glm::angle(glm::inverse(rest) * turned));
  EXPECT_NEAR(angle, 60.0f, 0.5f);
  p.connected = false;
  rig.Apply(p);
  EXPECT_FALSE(rig.instance.has_joint_override(head));
}

// Two axes drive the default graph's look-at target slot: the head turns away from the pose of an
// instance without the binding, and the two stick directions turn it differently.
TEST(Bindings, TargetBindingDrivesTheLookAtSlot) {
  const char* text =
      "[[entities.bindings]]\naxes = [\"rightx\", \"righty\"]\ntarget = \"look\"\n"
      "origin = [0.0, 1.6, 2.0]\noffset = [1.5, 0.5]\ndeadzone = 0.0\n";
  int head = -1;
  const auto& names = DefaultGraph()->rig->skeleton.names;
  for (size_t s = 0; s < names.size(); ++s) {
    if (names[s] == "head") head = static_cast<int>(s);
  }
  ASSERT_GE(head, 0);
  auto head_after = [&](float rightx) {
    Rig rig(text);
    input::PadSnapshot p = Pad();
    p.pad.axes[static_cast<size_t>(input::PadAxis::kRightX)] = rightx;
    for (int i = 0; i < 30; ++i) {
      rig.Apply(p);
      rig.instance.Tick();
    }
    return rig.instance.local_pose()[static_cast<size_t>(head)].rotation;
  };
  graph::GraphInstance plain(DefaultGraph());
  for (int i = 0; i < 30; ++i) plain.Tick();
  const glm::quat free = plain.local_pose()[static_cast<size_t>(head)].rotation;
  const glm::quat right = head_after(1.0f), left = head_after(-1.0f);
  EXPECT_GT(glm::degrees(glm::angle(glm::inverse(free) * right)), 5.0f);
  EXPECT_GT(glm::degrees(glm::angle(glm::inverse(left) * right)), 10.0f);
}

TEST(Bindings, ApplyingDoesNotAllocate) {
  Rig rig(
      "[[entities.bindings]]\naxis = \"lefty\"\nparam = \"speed\"\nsmoothing = 0.1\n"
      "[[entities.bindings]]\nbutton = \"a\"\nparam = \"wave\"\n"
      "[[entities.bindings]]\nbutton = \"usage.b3\"\nparam = \"wave\"\n"
      "[[entities.bindings]]\naxes = [\"rightx\", \"usage.rz\"]\njoint = \"head\"\n");
  input::PadSnapshot p = Pad();
  std::snprintf(p.raw[0].name, sizeof p.raw[0].name, "rz");
  p.raw_count = 1;
  rig.Apply(p);  // warm
  const long before = posecast::test::AllocationCount();
  for (int i = 0; i < 200; ++i) {
    p.pad.axes[1] = std::sin(static_cast<float>(i) * 0.1f);
    p.pad.buttons = (i / 10) % 2;
    p.raw[0].axis = std::cos(static_cast<float>(i) * 0.1f);
    rig.Apply(p);
  }
  EXPECT_EQ(posecast::test::AllocationCount(), before);
}

// The whole tick with bindings and a take: the input hook reads the hub, smoothed bindings write
// a parameter and a joint override every tick, the take records them and the poses, and the
// writer thread formats and writes them, all without one allocation once the take has started.
TEST(Bindings, TicksWithBindingsAndATakeDoNotAllocate) {
  POSECAST_REQUIRE_SHARED("hid");
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("posecast_bind_alloc_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  ManualClock clock{1'000'000'000};
  EngineOptions options;
  options.workers = 1;
  Engine engine(clock, options, nullptr);
  std::string error;
  std::vector<std::string> problems;
  ASSERT_TRUE(engine.AddRig({"default", "default"}, &error)) << error;
  ASSERT_TRUE(engine.AddGraph({"default", "default", "default"}, &problems));
  const ConfigResult parsed = ParseConfig(R"(
[[entities]]
id = "demo"
record = true
[[entities.bindings]]
axis = "leftx"
param = "speed"
smoothing = 2.0
range = [-8.0, 8.0]
deadzone = 0.0
[[entities.bindings]]
axes = ["leftx", "lefty"]
joint = "head"
smoothing = 2.0
deadzone = 0.0
)",
                                          "alloc.toml", ".");
  ASSERT_TRUE(parsed.config) << Joined(parsed.problems);
  ASSERT_NE(engine.CreateEntity(parsed.config->entities[0], 0, &error), 0u) << error;

  std::vector<uint8_t> descriptor;
  ASSERT_TRUE(input::LoadDescriptorFile(
      (testing::SharedDir() / "hid" / "xbox_series_bt_0b13.desc.hex").string(), descriptor, error))
      << error;
  auto fake = std::make_unique<input::FakeDeviceSource>();
  input::FakeDeviceSource* device = fake.get();
  input::DeviceInfo info;
  info.path = "fake:pad";
  info.vendor_id = 0x045e;
  info.product_id = 0x0b13;
  device->Plug(info, descriptor);
  std::vector<std::unique_ptr<input::DeviceSource>> sources;
  sources.push_back(std::move(fake));
  input::PadMappingSet pads;
  ASSERT_TRUE(input::LoadPadMappings(input::DefaultPadsFile(), pads, error)) << error;
  input::HubOptions hub_options;
  hub_options.mappings = &pads;
  hub_options.scan_interval_ms = 600000;  // one scan: enumeration allocates
  hub_options.log = [](std::string_view) {};
  input::InputHub hub(std::move(sources), hub_options);
  PuppetOptions puppet_options;
  puppet_options.take_dir = dir;
  std::unique_ptr<Puppet> puppet =
      Puppet::Create(*parsed.config, engine, &hub, puppet_options, &problems);
  ASSERT_NE(puppet, nullptr) << Joined(problems);
  Puppet* pp = puppet.get();
  engine.set_input_hook([pp](int64_t tick, int advance) { pp->OnInput(tick, advance); });
  engine.set_evaluated_hook([pp](int64_t tick, int advance) { pp->OnEvaluated(tick, advance); });
  engine.set_input_observer([pp](int64_t tick, const Command& c) { pp->OnCommand(tick, c); });
  hub.Start();
  for (int i = 0; i < 400 && !device->IsOpen(info.path); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_TRUE(device->IsOpen(info.path));
  // A real report with the left stick pushed fully right (X = 0xffff).
  ASSERT_TRUE(device->Send(info.path, {0x01, 0xff, 0xff, 0x5f, 0x80, 0xeb, 0x7f, 0x85, 0x80, 0x00,
                                       0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00}));
  input::PadSnapshot pad;
  for (int i = 0; i < 400 && !(hub.Latest(0, pad) && pad.reports == 1); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_EQ(pad.reports, 1u);
  ASSERT_GT(pad.pad.axes[0], 0.9f);
  for (int t = 0; t < 20; ++t) engine.RunTick(t, 1);  // the take starts, rings and files warm
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const long before = posecast::test::AllocationCount();
  for (int t = 20; t < 220; ++t) {
    engine.RunTick(t, 1);
    if (t % 20 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(30));  // writer runs
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const long during = posecast::test::AllocationCount() - before;
  hub.Stop();
  const std::vector<std::filesystem::path> files = puppet->take_files();
  puppet.reset();  // closes the take
  EXPECT_EQ(during, 0);
  ASSERT_EQ(files.size(), 1u);
  std::ifstream in(files[0]);
  std::string line;
  int sets = 0, joints = 0, poses = 0;
  while (std::getline(in, line)) {
    sets += line.find("\"set\":0") != std::string::npos;
    joints += line.find("\"joint\":") != std::string::npos;
    poses += line.find("\"pose\":") != std::string::npos;
  }
  EXPECT_GT(sets, 150);  // the smoothed stick moves the parameter every tick
  EXPECT_GT(joints, 150);
  EXPECT_EQ(poses, 220);
  std::filesystem::remove_all(dir);
}

// On ticks, not wall time: a report the hub has read before tick N is applied on tick N, so the
// bound entity leaves its unbound twin exactly there (the live path end to end, with the wall
// clock's slack, is in live_test.cc).
TEST(Bindings, AReportReadBeforeATickChangesThePoseOnThatTick) {
  POSECAST_REQUIRE_SHARED("hid");
  ManualClock clock{1'000'000'000};
  EngineOptions options;
  options.workers = 0;
  Engine engine(clock, options, nullptr);
  std::string error;
  std::vector<std::string> problems;
  ASSERT_TRUE(engine.AddRig({"default", "default"}, &error)) << error;
  ASSERT_TRUE(engine.AddGraph({"default", "default", "default"}, &problems));
  const ConfigResult parsed = ParseConfig(R"(
[[entities]]
id = "demo"
[[entities.bindings]]
axis = "leftx"
param = "speed"
range = [-8.0, 8.0]
deadzone = 0.0
[[entities]]
id = "twin"
)",
                                          "tick.toml", ".");
  ASSERT_TRUE(parsed.config) << Joined(parsed.problems);
  const uint32_t demo = engine.CreateEntity(parsed.config->entities[0], 0, &error);
  const uint32_t twin = engine.CreateEntity(parsed.config->entities[1], 0, &error);
  ASSERT_TRUE(demo != 0 && twin != 0) << error;
  std::vector<uint8_t> descriptor;
  ASSERT_TRUE(input::LoadDescriptorFile(
      (testing::SharedDir() / "hid" / "xbox_series_bt_0b13.desc.hex").string(), descriptor, error))
      << error;
  auto fake = std::make_unique<input::FakeDeviceSource>();
  input::FakeDeviceSource* device = fake.get();
  input::DeviceInfo info;
  info.path = "fake:pad";
  info.vendor_id = 0x045e;
  info.product_id = 0x0b13;
  device->Plug(info, descriptor);
  std::vector<std::unique_ptr<input::DeviceSource>> sources;
  sources.push_back(std::move(fake));
  input::PadMappingSet pads;
  ASSERT_TRUE(input::LoadPadMappings(input::DefaultPadsFile(), pads, error)) << error;
  input::HubOptions hub_options;
  hub_options.mappings = &pads;
  hub_options.log = [](std::string_view) {};
  input::InputHub hub(std::move(sources), hub_options);
  std::unique_ptr<Puppet> puppet = Puppet::Create(*parsed.config, engine, &hub, {}, &problems);
  ASSERT_NE(puppet, nullptr) << Joined(problems);
  Puppet* pp = puppet.get();
  engine.set_input_hook([pp](int64_t tick, int advance) { pp->OnInput(tick, advance); });
  hub.Start();
  // Waits on the hub's reader thread (not a timing assertion): the bound is only a hang guard.
  const auto wait_until = [](auto done) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (!done() && std::chrono::steady_clock::now() < end) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return done();
  };
  ASSERT_TRUE(wait_until([&] { return device->IsOpen(info.path); }));
  auto same = [&] {
    const std::span<const glm::mat4> a = engine.palette(demo), b = engine.palette(twin);
    return std::equal(a.begin(), a.end(), b.begin(), b.end());
  };
  for (int t = 0; t < 10; ++t) {
    engine.RunTick(t, 1);
    ASSERT_TRUE(same()) << "tick " << t << ": the stick at rest must not move the entity";
  }
  // Left stick fully right, read by the hub between tick 9 and tick 10.
  ASSERT_TRUE(device->Send(info.path, {0x01, 0xff, 0xff, 0x5f, 0x80, 0xeb, 0x7f, 0x85, 0x80, 0x00,
                                       0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00}));
  input::PadSnapshot pad;
  ASSERT_TRUE(wait_until([&] { return hub.Latest(0, pad) && pad.reports == 1; }));
  engine.RunTick(10, 1);
  EXPECT_FALSE(same()) << "the report read before tick 10 did not change tick 10's pose";
  hub.Stop();
  engine.set_input_hook(nullptr);
}

// The replay source delivers the recording's reports at their recorded offsets.
TEST(ReplaySource, PacesReportsByTheirTimestamps) {
  POSECAST_REQUIRE_SHARED("hid");
  input::ReplayTrack track;
  std::string error;
  ASSERT_TRUE(input::LoadReplayTrack(
      (testing::SharedDir() / "hid" / "pdp_ps4_media_remote_bt.hidrecord").string(), "", "", track,
      error))
      << error;
  ASSERT_GE(track.messages.size(), 4u);
  input::ReplaySourceOptions options;
  options.lead_in_ms = 20;
  int64_t t0 = 0;
  options.on_start = [&t0](int64_t ns, size_t) { t0 = ns; };
  auto source = input::MakeReplaySource(track, "pdp", options);
  const std::vector<input::DeviceInfo> devices = source->Enumerate();
  ASSERT_EQ(devices.size(), 1u);
  EXPECT_EQ(devices[0].path, "replay:pdp");
  EXPECT_EQ(devices[0].vendor_id, 0x0e6f);
  auto connection = source->Open(devices[0], error);
  ASSERT_NE(connection, nullptr) << error;
  EXPECT_EQ(connection->descriptor(), track.descriptor);
  std::vector<uint8_t> buffer(256);
  // Pacing is wall-clock behaviour (the source sleeps until each report is due): never early is
  // exact, "not much later" is a bound for a loaded, shared machine.
  const int64_t kLoadedMachineLatenessNs = int64_t{testing::GenerousMs(250)} * 1'000'000;
  for (size_t i = 0; i < 3; ++i) {  // reports at 0, 0.11 and 2.97 s
    int n = 0;
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while ((n = connection->Read(buffer, 50)) == 0 && std::chrono::steady_clock::now() < give_up) {
    }
    ASSERT_GT(n, 0) << "report " << i << " never came";
    const int64_t now = std::chrono::duration_cast<std::chrono::nanoseconds>(
                            std::chrono::steady_clock::now().time_since_epoch())
                            .count();
    ASSERT_EQ(n, static_cast<int>(track.messages[i].bytes.size()));
    EXPECT_TRUE(
        std::equal(track.messages[i].bytes.begin(), track.messages[i].bytes.end(), buffer.begin()));
    const int64_t due = t0 + static_cast<int64_t>(*track.messages[i].time * 1e9);
    EXPECT_GE(now, due) << i;               // never early
    EXPECT_LT(now - due, kLoadedMachineLatenessNs) << i;
  }
}

}  // namespace
}  // namespace posecast::daemon
