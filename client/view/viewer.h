// posecast-view's core, shared by the window and headless modes: keeps the client library's
// entities in step with uploaded meshes (fetched by content hash, one per rig asset), samples
// each entity's palette at a tick into its last good pose, and draws them. No animation logic:
// palettes come from the stream.
#pragma once

#include <cstdint>
#include <deque>
#include <map>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "client/lib/client.h"
#include "client/view/renderer.h"
#include "client/view/scene.h"

namespace posecast::view {

struct ViewedEntity {
  uint32_t id = 0;
  std::string name;
  std::string rig;
  int mesh = -1;  // renderer mesh, -1 until the asset parsed
  bool has_pose = false;
  uint32_t pose_tick = 0;
  std::vector<glm::mat4> palette;  // last good pose
  std::vector<float> morph_weights;
  glm::mat4 model{1.0f};
  glm::vec3 color{0.85f, 0.62f, 0.42f};
  std::string problem;  // last problem reported for this entity (logged once per change)
};

class Viewer {
 public:
  Viewer(client::Client* client, Renderer* renderer) : client_(client), renderer_(renderer) {}

  // Matches the client's entity list: new entities get their rig's mesh (fetched and parsed
  // once per content hash; failures are logged and retried later), gone ones are dropped.
  void SyncEntities();
  // Samples every entity at `tick` (fractional server tick); a palette that does not fit its
  // mesh is refused, keeping the last good pose. Returns how many entities have a pose.
  int UpdatePoses(double tick);
  // True when every entity with a mesh holds a frame at or after `tick`.
  bool AllHaveTick(uint32_t tick) const;
  // Draws the entities (a grid when there are several) framed by the orbit camera.
  void Render(int width, int height, const OrbitCamera& camera, glm::mat4* view, glm::mat4* proj);

  const std::vector<ViewedEntity>& entities() const { return entities_; }
  std::vector<std::string> entity_names() const;
  int ready_count() const;  // entities with a mesh and a pose
  // Last problems (newest last) for the HUD; also written to stderr when they happen.
  const std::deque<std::string>& messages() const { return messages_; }
  void Log(const std::string& line);
  glm::vec3 background{0.11f, 0.12f, 0.15f};

 private:
  int MeshFor(const client::EntityState& entity, std::string* error);
  void SetProblem(ViewedEntity* e, const std::string& problem);

  client::Client* client_;
  Renderer* renderer_;
  std::vector<ViewedEntity> entities_;
  struct MeshEntry {
    int mesh = -1;
    int num_joints = 0;
    glm::vec3 min{0.0f}, max{0.0f};
    std::string error;  // parse failure (not retried for the same hash)
  };
  std::map<protocol::ContentHash, MeshEntry> meshes_;
  std::vector<DrawItem> items_;
  std::deque<std::string> messages_;
  std::vector<glm::mat4> sample_palette_;
};

}  // namespace posecast::view
