// What the I/O thread reads about rigs, graphs and entities (validation, lists, assets, pose
// queries): an immutable snapshot, replaced as a whole by the entity registry whenever rigs,
// graphs or entities change. Entities are sorted by id, so lookups are binary searches.
#pragma once

#include <cstdint>
#include <glm/glm.hpp>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "anim/graph/graph_def.h"
#include "protocol/messages.h"
#include "server/daemon/hit_scene.h"
#include "server/daemon/pose_history.h"
#include "server/daemon/rig_asset.h"

namespace posecast::daemon {

struct GraphEntry {
  std::string name;
  std::string rig;  // rig name
  std::shared_ptr<const graph::GraphDef> def;
  std::string source;  // the graph file's text ("" for the embedded default graph)
};

struct CatalogEntity {
  uint32_t id = 0;
  std::string name, rig, graph;
  protocol::Placement placement;
  glm::mat4 placement_matrix{1.0f};  // model -> world
  std::shared_ptr<const graph::GraphDef> def;
  std::shared_ptr<const LoadedRig> rig_asset;
  std::shared_ptr<WorldHistory> history;
};

struct Catalog {
  std::vector<std::shared_ptr<const LoadedRig>> rigs;
  std::vector<GraphEntry> graphs;
  std::vector<CatalogEntity> entities;  // sorted by id
  // Hit queries' posed scenes of recent ticks, for these entities (a new catalogue starts empty).
  std::shared_ptr<HitSceneCache> hit_scenes = std::make_shared<HitSceneCache>();
  const CatalogEntity* FindEntity(uint32_t id) const;
  const LoadedRig* FindRig(std::string_view name) const;
  const LoadedRig* FindRigByHash(const protocol::ContentHash& hash) const;
  const GraphEntry* FindGraph(std::string_view name) const;
};

}  // namespace posecast::daemon
