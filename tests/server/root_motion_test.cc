// Root motion in the daemon: the engine applies each tick's delta to the entity's placement, so
// the model matrix frames carry travels; the demo wander turns the character back so it stays
// in a bounded area; the state file carries the placement across a restart.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "server/daemon/engine.h"
#include "server/daemon/state_store.h"

namespace posecast::daemon {
namespace {

std::unique_ptr<Engine> DemoEngine(Clock& clock, uint32_t* id, bool wander, float x = 0.0f) {
  auto engine = std::make_unique<Engine>(clock, EngineOptions{}, nullptr);
  std::string error;
  EXPECT_TRUE(engine->AddRig({"default", "default"}, &error)) << error;
  std::vector<std::string> problems;
  EXPECT_TRUE(engine->AddGraph({"default", "default", "default"}, &problems));
  EntityConfig e;
  e.id = "demo";
  e.wander = wander;
  e.position[0] = x;
  *id = engine->CreateEntity(e, 0, &error);
  EXPECT_NE(*id, 0u) << error;
  return engine;
}

glm::vec3 ModelPosition(const Engine& engine, uint32_t id) {
  return glm::vec3(engine.model(id)[3]);
}

TEST(RootMotion, DemoEntityTravelsAndStaysWithinABoundedArea) {
  ManualClock clock{0};
  uint32_t id = 0;
  auto engine = DemoEngine(clock, &id, true, 3.0f);
  engine->RunTick(0, 1);
  const glm::vec3 start = ModelPosition(*engine, id);
  EXPECT_NEAR(start.x, 3.0f, 0.2f);  // the configured position, then the root motion
  float farthest = 0.0f;
  int moving_ticks = 0;
  glm::vec3 last = start;
  for (int t = 1; t < 5 * 60 * 60; ++t) {  // five minutes of demo
    engine->RunTick(t, 1);
    const glm::vec3 p = ModelPosition(*engine, id);
    const glm::vec2 ground(p.x - start.x, p.z - start.z);
    farthest = std::max(farthest, glm::length(ground));
    ASSERT_LT(glm::length(ground), 20.0f) << "tick " << t;
    if (glm::length(glm::vec2(p.x - last.x, p.z - last.z)) > 1e-4f) ++moving_ticks;
    last = p;
  }
  EXPECT_GT(farthest, kWanderRadius);  // it really travels, out to where the wander turns it
  EXPECT_GT(moving_ticks, 5 * 60 * 60 / 2);
  // The wander turned it: the facing changed.
  EXPECT_NE(engine->instance(id)->placement().yaw, 0.0f);
}

TEST(RootMotion, WithoutWanderTheEntityWalksStraightAtItsSpeed) {
  ManualClock clock{0};
  uint32_t id = 0;
  auto engine = DemoEngine(clock, &id, false);
  Command set;
  set.kind = Command::Kind::kSetParam;
  set.entity_id = id;
  set.param = engine->catalog()->entities.front().def->FindParam("speed");
  set.value.x = 2.0f;
  engine->Push(std::move(set));
  for (int t = 0; t < 120; ++t) engine->RunTick(t, 1);
  const glm::vec3 a = ModelPosition(*engine, id);
  for (int t = 120; t < 240; ++t) engine->RunTick(t, 1);
  const glm::vec3 b = ModelPosition(*engine, id);
  EXPECT_NEAR(b.z - a.z, 4.0f, 0.4f);  // 2 s at 2 m/s along the facing (+Z)
  EXPECT_NEAR(b.x - a.x, 0.0f, 0.01f);
}

TEST(RootMotion, StateFileCarriesThePlacementAcrossARestart) {
  ManualClock clock{0};
  uint32_t id = 0;
  auto engine = DemoEngine(clock, &id, true);
  for (int t = 0; t < 20 * 60; ++t) engine->RunTick(t, 1);
  const anim::RootPlacement before = engine->instance(id)->placement();
  ASSERT_GT(glm::length(before.position), 1.0);
  const auto dir = std::filesystem::temp_directory_path() /
                   ("posecast_root_motion_" + std::to_string(::getpid()));
  std::string error;
  ASSERT_TRUE(WriteStateFile(dir, engine->Snapshot(), &error)) << error;
  const std::optional<EngineSnapshot> state = ReadStateFile(dir, &error);
  std::filesystem::remove_all(dir);
  ASSERT_TRUE(state) << error;
  ManualClock clock2{0};
  Engine restored(clock2, EngineOptions{}, nullptr);
  ASSERT_TRUE(restored.AddRig({"default", "default"}, &error)) << error;
  std::vector<std::string> problems;
  ASSERT_TRUE(restored.AddGraph({"default", "default", "default"}, &problems));
  CreateOptions options;
  options.id = state->entities[0].id;
  options.graph_state = state->entities[0].graph_state;
  const CreateResult r = restored.Create(state->entities[0].config, options);
  ASSERT_TRUE(r.graph_state_restored) << r.warning;
  // The next tick continues from there (the restarted wander counts its own ticks, so the
  // speed may differ: one tick moves at most 8 m/s / 60).
  engine->RunTick(20 * 60, 1);
  restored.RunTick(0, 1);  // the entity reaches the tick thread with this tick
  EXPECT_LT(glm::length(restored.instance(r.id)->placement().position - before.position), 0.15);
  EXPECT_NEAR(restored.instance(r.id)->placement().yaw, before.yaw, 0.05);
  EXPECT_LT(glm::length(ModelPosition(restored, r.id) - ModelPosition(*engine, id)), 0.15f);
  // A fresh start would be back at the origin.
  EXPECT_GT(glm::length(ModelPosition(restored, r.id)), 1.0f);
}

}  // namespace
}  // namespace posecast::daemon
