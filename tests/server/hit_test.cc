// Hit queries: the posed scene's grid against a brute-force cast over every capsule (no
// sockets), and `posecast hit` against a real posecastd: a ray through the demo character's head
// hits `head` at that tick and misses at a tick after the body was turned away, a ray beside the
// body misses, the entity filter is respected, a tick outside the window and an unknown entity
// exit 1.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <glm/gtc/matrix_transform.hpp>
#include <nlohmann/json.hpp>
#include <random>
#include <thread>

#include "client/lib/client.h"
#include "server/daemon/config.h"
#include "server/daemon/hit_scene.h"
#include "server/daemon/rig_asset.h"
#include "support/process.h"
#include "support/raw_peer.h"
#include "tests/test_support.h"

namespace posecast {
namespace {

using daemon::HitRay;
using daemon::HitResult;
using daemon::HitTarget;
using daemon::PosedScene;
using daemon::WorldHistory;

// Entities of two joints (a body and a head capsule) scattered over a square; the scene's cast
// must find what testing every capsule finds.
TEST(PosedScene, GridCastEqualsBruteForce) {
  const std::vector<glm::mat4> binds(2, glm::mat4(1.0f));
  const std::vector<anim::Capsule> capsules{{glm::vec3(0, 0.3f, 0), glm::vec3(0, 1.3f, 0), 0.3f},
                                            {glm::vec3(0, 1.7f, 0), glm::vec3(0, 1.7f, 0), 0.15f}};
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> where(-40.0f, 40.0f), unit(-1.0f, 1.0f);
  std::vector<std::unique_ptr<WorldHistory>> histories;
  std::vector<HitTarget> targets;
  std::vector<glm::vec3> positions;
  const std::vector<glm::mat4> palette(2, glm::mat4(1.0f));
  for (uint32_t i = 0; i < 400; ++i) {
    histories.push_back(std::make_unique<WorldHistory>(binds, 4));
    const glm::vec3 p(where(rng), 0.0f, where(rng));
    positions.push_back(p);
    histories.back()->Record(10, glm::translate(glm::mat4(1.0f), p), palette);
    targets.push_back({i + 1, histories.back().get(), capsules});
  }
  PosedScene scene;
  scene.Build(10, targets);
  ASSERT_TRUE(scene.complete());
  ASSERT_EQ(scene.entities(), 400u);
  int hits = 0;
  for (int q = 0; q < 2000; ++q) {
    HitRay ray;
    ray.origin = glm::vec3(where(rng) * 1.3f, 1.0f + unit(rng), where(rng) * 1.3f);
    ray.direction = glm::normalize(glm::vec3(unit(rng), 0.1f * unit(rng), unit(rng)));
    ray.max_distance = q % 2 == 0 ? 1000.0f : 10.0f;
    HitResult expected;
    for (size_t i = 0; i < positions.size(); ++i) {
      for (size_t j = 0; j < capsules.size(); ++j) {
        anim::Capsule c = capsules[j];
        c.a += positions[i];
        c.b += positions[i];
        float t = 0.0f;
        if (anim::RayCapsule(ray.origin, ray.direction, ray.max_distance, c, &t) &&
            (!expected.hit || t < expected.distance)) {
          expected = {true, static_cast<uint32_t>(i + 1), static_cast<int>(j), t, {}};
        }
      }
    }
    const HitResult got = scene.Cast(ray);
    ASSERT_EQ(got.hit, expected.hit) << q;
    if (!got.hit) continue;
    ++hits;
    EXPECT_EQ(got.entity_id, expected.entity_id) << q;
    EXPECT_EQ(got.joint, expected.joint) << q;
    EXPECT_NEAR(got.distance, expected.distance, 1e-4f) << q;
    EXPECT_LT(glm::length(got.point - (ray.origin + got.distance * ray.direction)), 1e-4f);
    // Only the entity hit: the same answer; only another one: not that entity.
    const uint32_t only[] = {expected.entity_id};
    EXPECT_EQ(scene.Cast(ray, only).entity_id, expected.entity_id);
    const uint32_t other[] = {expected.entity_id == 1 ? 2u : 1u};
    const HitResult filtered = scene.Cast(ray, other);
    EXPECT_TRUE(!filtered.hit || filtered.entity_id == other[0]);
  }
  EXPECT_GT(hits, 100);  // the rays do find entities
  // A tick no history holds: nobody is there.
  PosedScene empty;
  empty.Build(11, targets);
  EXPECT_FALSE(empty.complete());
  EXPECT_EQ(empty.entities(), 0u);
}

// [rigs.NAME.capsules]: a joint's radius and ends replaced, bad entries named; applied at load.
TEST(HitCapsules, ConfigOverridesTheDerivedCapsules) {
  const char* text = R"(
[rigs.default.capsules]
head = { radius = 0.2 }
hand_l = { radius = 0.05, from = [0, 0, 0], to = [0, 0.1, 0] }
)";
  daemon::ConfigResult r = daemon::ParseConfig(text, "test.toml", "/base");
  ASSERT_TRUE(r.config) << (r.problems.empty() ? "" : r.problems[0]);
  const daemon::RigConfig* rig = nullptr;
  for (const daemon::RigConfig& c : r.config->rigs) {
    if (c.name == "default") rig = &c;
  }
  ASSERT_NE(rig, nullptr);
  ASSERT_EQ(rig->capsules.size(), 2u);
  std::string error;
  const auto plain = daemon::LoadRigAsset("default", "default", &error);
  ASSERT_NE(plain, nullptr) << error;
  const auto changed = daemon::LoadRigAsset("default", "default", &error, rig->capsules);
  ASSERT_NE(changed, nullptr) << error;
  const auto index = [&](const std::string& name) {
    size_t j = 0;
    while (j < plain->joint_names.size() && plain->joint_names[j] != name) ++j;
    return j;
  };
  const size_t head = index("head"), hand = index("hand_l");
  ASSERT_LT(head, plain->capsules.size());
  ASSERT_LT(hand, plain->capsules.size());
  // Derived: every joint with vertices has one; the head's is round, about a head's size.
  EXPECT_GT(plain->capsules[head].radius, 0.08f);
  EXPECT_LT(plain->capsules[head].radius, 0.2f);
  EXPECT_EQ(changed->capsules[head].radius, 0.2f);
  EXPECT_EQ(changed->capsules[head].a, plain->capsules[head].a);
  EXPECT_EQ(changed->capsules[hand].radius, 0.05f);
  EXPECT_NEAR(glm::length(changed->capsules[hand].b - changed->capsules[hand].a), 0.1f, 1e-5f);
  // An unknown joint is a load error naming it; bad values are config problems naming the key.
  daemon::ConfigResult nose =
      daemon::ParseConfig("[rigs.default.capsules]\nnose = { radius = 1 }\n", "t.toml", "/");
  ASSERT_TRUE(nose.config);
  EXPECT_EQ(daemon::LoadRigAsset("default", "default", &error, nose.config->rigs.back().capsules),
            nullptr);
  EXPECT_NE(error.find("capsules.nose"), std::string::npos) << error;
  for (const char* bad :
       {"[rigs.default.capsules]\nhead = { radius = -1 }\n",
        "[rigs.default.capsules]\nhead = { from = [0, 0, 0] }\n",
        "[rigs.default.capsules]\nhead = { size = 1 }\n", "[rigs.default]\npath = \"x.glb\"\n"}) {
    daemon::ConfigResult refused = daemon::ParseConfig(bad, "t.toml", "/");
    EXPECT_FALSE(refused.config) << bad;
    ASSERT_FALSE(refused.problems.empty()) << bad;
    EXPECT_NE(refused.problems[0].find("rigs.default"), std::string::npos) << refused.problems[0];
  }
}

struct HitLine {
  int status = 0;
  nlohmann::json json;
  std::string err;
};

HitLine Hit(const std::string& address, uint32_t tick, const glm::vec3& o, const glm::vec3& d,
            std::vector<std::string> extra = {}) {
  std::vector<std::string> args{"hit", address, "--tick", std::to_string(tick), "--ray"};
  char ray[256];
  std::snprintf(ray, sizeof(ray), "%.9g,%.9g,%.9g,%.9g,%.9g,%.9g", o.x, o.y, o.z, d.x, d.y, d.z);
  args.emplace_back(ray);
  args.insert(args.end(), extra.begin(), extra.end());
  const testing::ProgramResult r = testing::RunProgram(testing::PosecastBinary(), args);
  HitLine line;
  line.status = r.status;
  line.err = r.err;
  if (r.status == 0) line.json = nlohmann::json::parse(r.out);
  return line;
}

// The head's world matrix at a tick from `posecast pose` (the way a user aims).
struct Head {
  uint32_t tick = 0;
  glm::vec3 position{0.0f}, up{0.0f};
};
// tick 0 when the daemon answered no pose (`must`: a test failure too).
Head PoseHead(const std::string& address, const std::string& entity, bool must = true) {
  const testing::ProgramResult r =
      testing::RunProgram(testing::PosecastBinary(), {"pose", address, entity, "--joints", "head"});
  if (must) {
    EXPECT_EQ(r.status, 0) << r.err;
  }
  Head h;
  if (r.status != 0) return h;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  const nlohmann::json& w = j["joints"][0]["world"];
  h.tick = j["tick"].get<uint32_t>();
  h.up = glm::normalize(glm::vec3(w[4].get<float>(), w[5].get<float>(), w[6].get<float>()));
  h.position = glm::vec3(w[12].get<float>(), w[13].get<float>(), w[14].get<float>());
  return h;
}

TEST(DaemonIntegration, HitCommandFindsTheHeadWhereItWasAtThatTick) {
  const auto dir = testing::FreshTempDir("hit");
  {
    // A window of 50 s, so that the slow steps of a loaded machine stay inside it.
    std::ofstream config(dir / "world.toml");
    config << "controller_token = \"secret\"\n[limits]\nhistory_ticks = 3000\n"
              "[[entities]]\nid = \"demo\"\n"
              "[[entities]]\nid = \"other\"\nposition = [0, 0, 3]\n";
  }
  testing::DaemonProcess d(
      {"--listen", "127.0.0.1:0", "--config", (dir / "world.toml").string(), "--for", "60s"});
  const uint16_t port = d.Port();
  ASSERT_NE(port, 0) << d.Log();
  const std::string address = "127.0.0.1:" + std::to_string(port);
  // Until the daemon has ticked (a loaded machine may take seconds; generous bound).
  Head before = PoseHead(address, "demo", false);
  for (int i = 0; i < 300 && before.tick == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    before = PoseHead(address, "demo", false);
  }
  ASSERT_GT(before.tick, 0u);
  // Through the head's capsule, 8 cm above the head joint along the head's up axis, from 5 m
  // to the side (-x) and from 5 m behind (-z, through demo and on to `other` 3 m behind it).
  const glm::vec3 aim = before.position + 0.08f * before.up;
  const glm::vec3 side(-5, 0, 0), x(1, 0, 0), z(0, 0, 1);
  HitLine h = Hit(address, before.tick, aim + side, x);
  ASSERT_EQ(h.status, 0) << h.err;
  EXPECT_EQ(h.json["hit"], true) << h.json;
  EXPECT_EQ(h.json["tick"].get<uint32_t>(), before.tick);
  EXPECT_EQ(h.json["entity"], "demo");
  EXPECT_EQ(h.json["joint"], "head");
  const float distance = h.json["distance"].get<float>();
  EXPECT_GT(distance, 4.7f);
  EXPECT_LT(distance, 5.0f);
  ASSERT_EQ(h.json["point"].size(), 3u);
  EXPECT_NEAR(h.json["point"][0].get<float>(), aim.x - 5.0f + distance, 1e-4f);
  EXPECT_NEAR(h.json["point"][1].get<float>(), aim.y, 1e-4f);
  EXPECT_EQ(h.json.size(), 6u);  // hit, tick, entity, joint, distance, point

  // Beside the body: 0.6 m in front of the head, and above it.
  h = Hit(address, before.tick, aim + side + glm::vec3(0, 0, -0.6f), x);
  ASSERT_EQ(h.status, 0) << h.err;
  EXPECT_EQ(h.json,
            nlohmann::json::parse("{\"hit\":false,\"tick\":" + std::to_string(before.tick) + "}"));
  h = Hit(address, before.tick, aim + side + glm::vec3(0, 0.5f, 0), x);
  EXPECT_EQ(h.json["hit"], false) << h.json;
  // Too short to reach it.
  h = Hit(address, before.tick, aim + side, x, {"--max-distance", "4"});
  EXPECT_EQ(h.json["hit"], false) << h.json;

  // The filter: from behind, demo is hit first, `other` 3 m further only when asked for alone.
  h = Hit(address, before.tick, aim - 5.0f * z, z);
  ASSERT_EQ(h.status, 0) << h.err;
  EXPECT_EQ(h.json["entity"], "demo") << h.json;
  h = Hit(address, before.tick, aim - 5.0f * z, z, {"--entities", "other"});
  ASSERT_EQ(h.status, 0) << h.err;
  EXPECT_EQ(h.json["entity"], "other") << h.json;
  EXPECT_GT(h.json["distance"].get<float>(), 7.5f) << h.json;
  h = Hit(address, before.tick, aim + side, x, {"--entities", "other"});
  EXPECT_EQ(h.json["hit"], false) << h.json;
  h = Hit(address, before.tick, aim + side, x, {"--entities", "demo,nobody"});
  EXPECT_EQ(h.status, 1);
  EXPECT_NE(h.err.find("nobody"), std::string::npos) << h.err;

  // Bend the body forward at the root (a joint override), so the head goes elsewhere.
  client::ClientOptions o;
  o.port = port;
  o.subscribe = false;
  client::Client c(o);
  std::string error;
  ASSERT_TRUE(c.Connect(&error)) << error;
  const client::EntityState* demo = c.FindEntityByName("demo");
  ASSERT_NE(demo, nullptr);
  protocol::SetJointOverride over;
  over.entity_id = demo->id;
  over.joint = demo->rig_state->joint_names[0];  // the root
  over.rotation[0] = std::sqrt(0.5f);            // 90 degrees about x
  over.rotation[3] = std::sqrt(0.5f);
  testing::RawPeer controller(port, protocol::Role::kController, "secret");
  ASSERT_TRUE(controller.ok());
  ASSERT_EQ(controller.Request(over, &error), protocol::MessageType::kOk) << error;
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const Head after = PoseHead(address, "demo");
  ASSERT_GT(after.tick, before.tick);
  EXPECT_GT(glm::length(after.position - before.position), 0.3f);  // far more than its radius
  h = Hit(address, after.tick, aim + side, x);
  ASSERT_EQ(h.status, 0) << h.err;
  EXPECT_EQ(h.json["hit"], false) << h.json;
  // The earlier tick still answers where the head was then.
  h = Hit(address, before.tick, aim + side, x);
  EXPECT_EQ(h.json["joint"], "head") << h.json;

  // Outside the window (a tick not recorded yet): exit 1 giving the window.
  h = Hit(address, after.tick + 100000, aim + side, x);
  EXPECT_EQ(h.status, 1);
  EXPECT_NE(h.err.find("history holds"), std::string::npos) << h.err;
}

}  // namespace
}  // namespace posecast
