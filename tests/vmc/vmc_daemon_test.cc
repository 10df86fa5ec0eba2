// posecastd's VMC links, checked with an independent OSC implementation (liblo's own oscdump and
// oscsend) and between two daemons, all on 127.0.0.1:
//   - oscdump on the out port sees /VMC/Ext/Bone/Pos for Hips and for Head >= 50 times a second;
//   - plain oscsend messages rotating Head 90 degrees about its up axis turn the head relative
//     to the neck (an undriven twin on the same graph keeps looking ahead);
//   - one daemon's VMC out into another's VMC in reproduces the pose within 1e-3 * H, and the
//     receiving daemon's take of that input replays bit for bit.
// The head turn is read back as a user would, with `posecast pose HOST:PORT ENTITY --tick T
// --joints head,neck`; the round trip compares whole poses through the client library's query.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "client/lib/client.h"
#include "server/daemon/rig_asset.h"
#include "server/vmc/humanoid.h"
#include "server/vmc/vmc_link.h"
#include "support/process.h"

extern char** environ;

namespace posecast {
namespace {

namespace fs = std::filesystem;
using testing::DaemonProcess;

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kSanitized = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif
#else
constexpr bool kSanitized = false;
#endif
// Messages per second per bone that oscdump must see: every tick at 60 Hz, at least 50; under
// AddressSanitizer the daemon runs several times slower on this shared machine, so the bound
// there only shows that frames keep coming.
constexpr double kMinBoneRate = 50.0;
constexpr double kMinBoneRateUnderSanitizer = 20.0;

fs::path TempDir(const std::string& name) { return posecast::testing::FreshTempDir("vmc_" + name); }

std::string Write(const fs::path& path, const std::string& text) {
  std::ofstream(path) << text;
  return path.string();
}

int Shell(const std::string& command, std::string* out) {
  out->clear();
  std::FILE* p = ::popen(command.c_str(), "r");
  if (p == nullptr) return -1;
  char buffer[4096];
  size_t n = 0;
  while ((n = std::fread(buffer, 1, sizeof buffer, p)) > 0) out->append(buffer, n);
  const int status = ::pclose(p);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

bool HaveLibloTools() {
  std::string out;
  return Shell("command -v oscdump >/dev/null && command -v oscsend >/dev/null", &out) == 0;
}

// A UDP port free on 127.0.0.1 right now (bound and released).
uint16_t FreeUdpPort() {
  std::string error;
  auto s = vmc::UdpSocket::Bind("127.0.0.1", 0, &error);
  return s == nullptr ? 0 : s->local_port();
}

// A child process with stdout to a file, killed (SIGTERM) when destroyed.
class Child {
 public:
  Child(const std::vector<std::string>& args, const fs::path& out) {
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    std::vector<char*> argv;
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    if (posix_spawnp(&pid_, argv[0], &actions, nullptr, argv.data(), environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&actions);
  }
  ~Child() {
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  bool running() const { return pid_ > 0; }

 private:
  pid_t pid_ = -1;
};

int CountLines(const fs::path& file, const std::string& a, const std::string& b) {
  std::ifstream in(file);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    if (line.find(a) != std::string::npos && line.find(b) != std::string::npos) ++n;
  }
  return n;
}

client::ClientOptions RawOptions(uint16_t port) {
  client::ClientOptions o;
  o.port = port;
  o.encoding = protocol::Encoding::kRaw;
  o.reconnect = false;
  return o;
}

// A joint's world rotation and position from a pose-query row (3x4, column-major).
struct World {
  glm::quat rotation;
  glm::vec3 position;
};
World ToWorld(const std::array<float, 12>& m) {
  glm::mat3 r;
  for (int c = 0; c < 3; ++c) {
    for (int k = 0; k < 3; ++k) r[c][k] = m[static_cast<size_t>(c * 3 + k)];
  }
  return {glm::normalize(glm::quat_cast(r)), glm::vec3(m[9], m[10], m[11])};
}

int JointIndex(const client::EntityState& e, const std::string& name) {
  const auto& names = e.rig_state->joint_names;
  const auto it = std::find(names.begin(), names.end(), name);
  return it == names.end() ? -1 : static_cast<int>(it - names.begin());
}

float AngleDeg(const glm::quat& a, const glm::quat& b) {
  const glm::quat d = glm::conjugate(a) * b;
  return glm::degrees(2.0f * std::acos(std::min(1.0f, std::fabs(d.w))));
}

// The tick to query: a couple of ticks behind the daemon's now, inside its pose history.
uint32_t RecentTick(client::Client& c) {
  return static_cast<uint32_t>(std::max(0.0, std::floor(c.ServerTickNow()) - 3.0));
}

TEST(VmcDaemon, OscdumpSeesHipsAndHeadEveryTick) {
  if (!HaveLibloTools()) GTEST_SKIP() << "liblo-tools (oscdump, oscsend) not installed";
  const fs::path dir = TempDir("oscdump");
  const uint16_t port = FreeUdpPort();
  ASSERT_NE(port, 0);
  Child dump({"oscdump", "-L", std::to_string(port)}, dir / "dump.txt");
  ASSERT_TRUE(dump.running());
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // oscdump binds its port
  DaemonProcess d({"--listen", "127.0.0.1:0", "--for", "20s", "--vmc-out",
                   "127.0.0.1:" + std::to_string(port), "--vmc-entity", "demo"});
  ASSERT_NE(d.Port(), 0) << d.Log();
  ASSERT_FALSE(d.WaitFor("vmc_out entity=demo").empty()) << d.Log();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const fs::path out = dir / "dump.txt";
  const auto t0 = std::chrono::steady_clock::now();
  const int hips0 = CountLines(out, "/VMC/Ext/Bone/Pos", "\"Hips\"");
  const int head0 = CountLines(out, "/VMC/Ext/Bone/Pos", "\"Head\"");
  std::this_thread::sleep_for(std::chrono::seconds(3));
  const int hips1 = CountLines(out, "/VMC/Ext/Bone/Pos", "\"Hips\"");
  const int head1 = CountLines(out, "/VMC/Ext/Bone/Pos", "\"Head\"");
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double hips_rate = (hips1 - hips0) / seconds, head_rate = (head1 - head0) / seconds;
  std::printf("oscdump: Hips %.1f/s, Head %.1f/s over %.2f s\n", hips_rate, head_rate, seconds);
  const double bound = kSanitized ? kMinBoneRateUnderSanitizer : kMinBoneRate;
  EXPECT_GE(hips_rate, bound);
  EXPECT_GE(head_rate, bound);
  // What oscdump printed is the VMC a Marionette expects, from start to Apply.
  EXPECT_GT(CountLines(out, "/VMC/Ext/OK i 1", ""), 0);
  EXPECT_GT(CountLines(out, "/VMC/Ext/Root/Pos sfffffff \"root\"", ""), 0);
  EXPECT_GT(CountLines(out, "/VMC/Ext/Blend/Val sf \"breathe\"", ""), 0);
  EXPECT_GT(CountLines(out, "/VMC/Ext/Blend/Apply", ""), 0);
}

TEST(VmcDaemon, OscsendTurnsTheHeadRelativeToTheNeck) {
  if (!HaveLibloTools()) GTEST_SKIP() << "liblo-tools (oscdump, oscsend) not installed";
  const fs::path dir = TempDir("oscsend");
  const std::string config = Write(dir / "puppet.toml", R"(
[[entities]]
id = "puppet"
vmc = { in = "127.0.0.1:0" }
[[entities]]
id = "twin"
)");
  DaemonProcess d({"--listen", "127.0.0.1:0", "--config", config, "--for", "30s"});
  const uint16_t port = d.Port();
  ASSERT_NE(port, 0) << d.Log();
  const std::string listen = d.WaitFor("vmc_in entity=puppet listen=127.0.0.1:");
  ASSERT_FALSE(listen.empty()) << d.Log();
  const std::string vmc_port = listen.substr(0, listen.find(' '));
  // 90 degrees about Unity's +Y (up): a plain message, no bundle, no /VMC/Ext/OK first.
  const std::string send = "oscsend 127.0.0.1 " + vmc_port +
                           " /VMC/Ext/Bone/Pos sfffffff Head 0 0 0 0 0.7071068 0 0.7071068";
  std::string out;
  for (int i = 0; i < 10; ++i) {
    ASSERT_EQ(Shell(send + " 2>&1", &out), 0) << out;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  client::Client c(RawOptions(port));
  std::string error;
  ASSERT_TRUE(c.Connect(&error)) << error;
  const client::EntityState* puppet = c.FindEntityByName("puppet");
  const client::EntityState* twin = c.FindEntityByName("twin");
  ASSERT_TRUE(puppet != nullptr && twin != nullptr);
  const int head = 0, neck = 1;  // in the order --joints asks for them
  const uint32_t tick = RecentTick(c);
  // `posecast pose`'s world matrices (4x4 column-major) as 3x4.
  auto pose_of = [&](const std::string& entity, std::vector<std::array<float, 12>>* joints) {
    std::string json;
    const std::string command = (testing::BinaryDir() / "server" / "posecast").string() +
                                " pose 127.0.0.1:" + std::to_string(port) + " " + entity +
                                " --tick " + std::to_string(tick) + " --joints head,neck";
    if (Shell(command, &json) != 0) return false;
    const nlohmann::json j = nlohmann::json::parse(json, nullptr, false);
    if (j.is_discarded() || j["tick"] != tick || j["joints"].size() != 2 ||
        j["joints"][0]["name"] != "head" || j["joints"][1]["name"] != "neck") {
      return false;
    }
    for (const auto& joint : j["joints"]) {
      std::array<float, 12> m{};
      for (int col = 0; col < 4; ++col) {
        for (int r = 0; r < 3; ++r)
          m[static_cast<size_t>(col * 3 + r)] = joint["world"][col * 4 + r];
      }
      joints->push_back(m);
    }
    return true;
  };
  std::vector<std::array<float, 12>> p, t;
  ASSERT_TRUE(pose_of("puppet", &p)) << "posecast pose puppet failed";
  ASSERT_TRUE(pose_of("twin", &t)) << "posecast pose twin failed";
  // The head's local rotation against its neck, compared with the rig's rest.
  std::string rig_error;
  const auto asset = daemon::LoadRigAsset("default", "default", &rig_error);
  ASSERT_NE(asset, nullptr) << rig_error;
  const anim::Skeleton& s = asset->rig->skeleton;
  int head_slot = -1;
  for (int i = 0; i < s.num_slots(); ++i) {
    if (s.names[static_cast<size_t>(i)] == "head") head_slot = i;
  }
  glm::quat head_model(1, 0, 0, 0);  // the head's rest model rotation (its T-pose one too)
  for (int j = head_slot; j >= 0; j = s.parents[static_cast<size_t>(j)]) {
    head_model = s.rest_pose[static_cast<size_t>(j)].rotation * head_model;
  }
  const glm::quat rest_local = s.rest_pose[static_cast<size_t>(head_slot)].rotation;
  auto relative = [&](const std::vector<std::array<float, 12>>& pose) {
    return glm::conjugate(ToWorld(pose[static_cast<size_t>(neck)]).rotation) *
           ToWorld(pose[static_cast<size_t>(head)]).rotation;
  };
  const glm::quat puppet_rel = relative(p), twin_rel = relative(t);
  EXPECT_NEAR(AngleDeg(rest_local, puppet_rel), 90.0f, 0.5f);
  EXPECT_LT(AngleDeg(rest_local, twin_rel), 10.0f);
  // Turned about the up axis: the turn, seen in the model frame, is about +-Y; a turn about
  // Unity's +Y (left-handed) looks to the character's right, glTF's -X.
  const glm::quat turn =
      head_model * glm::conjugate(rest_local) * puppet_rel * glm::conjugate(head_model);
  const glm::vec3 axis = glm::normalize(glm::vec3(turn.x, turn.y, turn.z));
  EXPECT_GT(std::fabs(axis.y), 0.999f) << axis.x << " " << axis.y << " " << axis.z;
  const glm::vec3 forward = turn * glm::vec3(0, 0, 1);
  EXPECT_LT(forward.x, -0.99f);
  std::printf("head against its neck: puppet %.2f deg from rest, twin %.2f deg\n",
              AngleDeg(rest_local, puppet_rel), AngleDeg(rest_local, twin_rel));
}

TEST(VmcDaemon, OneDaemonsOutIntoAnothersInReproducesThePoseAndTheTakeReplays) {
  const fs::path dir = TempDir("roundtrip");
  const std::string dst_config = Write(dir / "dst.toml", R"(
[[entities]]
id = "dst"
vmc = { in = "127.0.0.1:0" }
)");
  DaemonProcess b({"--listen", "127.0.0.1:0", "--config", dst_config, "--take-dir",
                   (dir / "takes").string(), "--for", "60s"});
  const uint16_t port_b = b.Port();
  ASSERT_NE(port_b, 0) << b.Log();
  const std::string listen = b.WaitFor("vmc_in entity=dst listen=127.0.0.1:");
  ASSERT_FALSE(listen.empty()) << b.Log();
  const std::string vmc_port = listen.substr(0, listen.find(' '));
  const fs::path take = b.WaitFor("take file=");
  ASSERT_FALSE(take.empty()) << b.Log();
  // The source walks (every limb moving), so only the pose that was sent matches.
  const std::string src_config = Write(dir / "src.toml", R"(
[[entities]]
id = "src"
params = { speed = 1.5 }
)");
  DaemonProcess a({"--listen", "127.0.0.1:0", "--config", src_config, "--for", "60s", "--vmc-out",
                   "127.0.0.1:" + vmc_port, "--vmc-entity", "src"});
  const uint16_t port_a = a.Port();
  ASSERT_NE(port_a, 0) << a.Log();
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));

  client::Client ca(RawOptions(port_a)), cb(RawOptions(port_b));
  std::string error;
  ASSERT_TRUE(ca.Connect(&error)) << error;
  ASSERT_TRUE(cb.Connect(&error)) << error;
  const client::EntityState* src = ca.FindEntityByName("src");
  const client::EntityState* dst = cb.FindEntityByName("dst");
  ASSERT_TRUE(src != nullptr && dst != nullptr);
  const float h = dst->rig_state->size_h;
  // The humanoid joints (the rig's root joint is not a VMC bone).
  std::vector<int> joints;
  for (const char* name :
       {"pelvis",     "spine_01",   "spine_02",   "spine_03", "neck",       "head",
        "clavicle_l", "upperarm_l", "lowerarm_l", "hand_l",   "clavicle_r", "upperarm_r",
        "lowerarm_r", "hand_r",     "thigh_l",    "calf_l",   "foot_l",     "toe_l",
        "thigh_r",    "calf_r",     "foot_r",     "toe_r"}) {
    joints.push_back(JointIndex(*dst, name));
    ASSERT_GE(joints.back(), 0) << name;
  }
  // Error between two poses: joint positions and points H/10 along each joint's axes (a shell,
  // so rotations of end joints count too). Positions are taken relative to the rig's root joint:
  // the source walks with root motion (its entity travels, issue 17), which VMC's bones do not
  // carry, and neither entity turns.
  const int root = JointIndex(*dst, "root");
  ASSERT_GE(root, 0);
  auto error_of = [&](const std::vector<std::array<float, 12>>& x,
                      const std::vector<std::array<float, 12>>& y) {
    float worst = 0.0f;
    const glm::vec3 xr = ToWorld(x[static_cast<size_t>(root)]).position;
    const glm::vec3 yr = ToWorld(y[static_cast<size_t>(root)]).position;
    for (int j : joints) {
      World a = ToWorld(x[static_cast<size_t>(j)]), b = ToWorld(y[static_cast<size_t>(j)]);
      a.position -= xr;
      b.position -= yr;
      worst = std::max(worst, glm::length(a.position - b.position));
      for (int axis = 0; axis < 3; ++axis) {
        glm::vec3 e(0.0f);
        e[axis] = 0.1f * h;
        worst = std::max(
            worst, glm::length((a.position + a.rotation * e) - (b.position + b.rotation * e)));
      }
    }
    return worst;
  };
  int compared = 0;
  for (int round = 0; round < 3; ++round) {
    const uint32_t tick_b = RecentTick(cb);
    std::vector<std::array<float, 12>> received;
    ASSERT_TRUE(cb.QueryPose(dst->id, tick_b, &received, &error)) << error;
    // The sent pose is one of the source's recent ticks: the best match is within the bound,
    // the next best is not (the pose moves more than that per tick). The window is shorter than
    // half a gait cycle (a whole cycle later the pose comes back).
    const uint32_t now_a = RecentTick(ca);
    float best = 1e9f, second = 1e9f;
    for (uint32_t t = now_a > 20 ? now_a - 20 : 0; t <= now_a; ++t) {
      std::vector<std::array<float, 12>> sent;
      if (!ca.QueryPose(src->id, t, &sent, &error)) continue;
      const float e = error_of(sent, received);
      if (e < best) {
        second = best;
        best = e;
      } else {
        second = std::min(second, e);
      }
    }
    std::printf("round trip: best match %.3g m, next %.3g m, bound 1e-3 * H = %.3g m\n", best,
                second, 1e-3 * h);
    EXPECT_LE(best, 1e-3f * h);
    EXPECT_GT(second, 1e-3f * h);
    ++compared;
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
  }
  EXPECT_EQ(compared, 3);

  // The receiving daemon recorded the VMC input in its take; it replays bit for bit.
  b.Signal(SIGTERM);
  EXPECT_EQ(b.Wait(), 0);
  std::ifstream in(take);
  std::string line;
  int joint_writes = 0;
  while (std::getline(in, line)) joint_writes += line.find("\"joint\":") != std::string::npos;
  EXPECT_GT(joint_writes, 22 * 30);
  std::string out;
  const std::string posecast = (testing::BinaryDir() / "server" / "posecast").string();
  EXPECT_EQ(Shell(posecast + " take replay " + take.string() + " 2>&1", &out), 0) << out;
  EXPECT_NE(out.find(" mismatches 0"), std::string::npos) << out;
  std::printf("%s", out.c_str());
}

}  // namespace
}  // namespace posecast
