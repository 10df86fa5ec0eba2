// Viewer-side layout and camera: where each entity is drawn (a grid when there are several)
// and an orbit camera that frames them; the per-frame JSON written beside headless PNGs.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include <glm/glm.hpp>

namespace posecast::view {

struct Bounds {
  glm::vec3 min{0.0f};
  glm::vec3 max{0.0f};
  bool empty = true;
  void Add(const glm::vec3& p);
  // Adds the 8 corners of a local box transformed by m.
  void AddBox(const glm::vec3& lo, const glm::vec3& hi, const glm::mat4& m);
};

struct OrbitCamera {
  float yaw = 0.45f;     // radians about +Y, 0 = looking down -Z from +Z (the character's front)
  float pitch = 0.18f;   // radians above the horizon
  float fov_y = 0.70f;   // vertical field of view, radians
  float zoom = 1.0f;     // distance multiplier (mouse wheel)
  // View and projection that fit `bounds` (a sphere around them) into a width/height viewport.
  void Frame(const Bounds& bounds, float aspect, glm::mat4* view, glm::mat4* projection) const;
};

// With count > 1, moves entity `index` to its grid cell on the ground plane (XZ), keeping its
// rotation, scale and height; cells are `spacing` apart, rows of ceil(sqrt(count)). With one
// entity the model matrix is returned unchanged (the world placement is drawn as streamed).
glm::mat4 GridPlacement(const glm::mat4& model, int index, int count, float spacing);

// Writes {"tick":…,"view":[16],"proj":[16],"entities":[ids]} (column-major).
bool WriteFrameJson(const std::filesystem::path& path, uint64_t tick, const glm::mat4& view,
                    const glm::mat4& projection, std::span<const std::string> entities,
                    std::string* error);

}  // namespace posecast::view
