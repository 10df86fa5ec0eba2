#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "server/daemon/state_store.h"

namespace posecast::daemon {
namespace {

TEST(StateStore, RoundTripsEntities) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("posecast_state_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  EngineSnapshot snap;
  snap.next_id = 9;
  EngineSnapshot::Entity e;
  e.id = 4;
  e.rig = "default";
  e.config.id = "hero";
  e.config.graph = "default";
  e.config.position[0] = 1.5f;
  e.config.wander = true;
  EntityConfig::Param p;
  p.name = "speed";
  p.number = 2.25;
  e.config.params.push_back(p);
  snap.entities.push_back(e);
  std::string error;
  ASSERT_TRUE(WriteStateFile(dir, snap, &error)) << error;
  std::optional<EngineSnapshot> back = ReadStateFile(dir, &error);
  ASSERT_TRUE(back) << error;
  EXPECT_EQ(back->next_id, 9u);
  ASSERT_EQ(back->entities.size(), 1u);
  EXPECT_EQ(back->entities[0].id, 4u);
  EXPECT_EQ(back->entities[0].config.id, "hero");
  EXPECT_EQ(back->entities[0].config.position[0], 1.5f);
  EXPECT_TRUE(back->entities[0].config.wander);
  EXPECT_EQ(back->entities[0].config.params[0].number, 2.25);
  std::filesystem::remove_all(dir);
  EXPECT_FALSE(ReadStateFile(dir, &error));
  EXPECT_TRUE(error.empty());  // no file is not an error
}

TEST(StateStore, RejectsDamagedFiles) {
  std::string error;
  for (const char* bad :
       {"", "[]", "{\"format\":2}", "{\"format\":1,\"next_id\":1,\"entities\":[{}]}",
        "{\"format\":1,\"next_id\":1,\"entities\":[{\"id\":1,\"name\":\"a\",\"rig\":\"r\",\"graph\":\"g\","
        "\"position\":[0,0,0],\"rotation\":[0,0,0,2],\"scale\":1}]}"}) {
    EXPECT_FALSE(ParseState(bad, &error)) << bad;
    EXPECT_FALSE(error.empty());
  }
}

}  // namespace
}  // namespace posecast::daemon
