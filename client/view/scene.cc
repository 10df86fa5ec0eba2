#include "client/view/scene.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include <glm/gtc/matrix_transform.hpp>

namespace posecast::view {

void Bounds::Add(const glm::vec3& p) {
  if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) return;
  if (empty) {
    min = max = p;
    empty = false;
  } else {
    min = glm::min(min, p);
    max = glm::max(max, p);
  }
}

void Bounds::AddBox(const glm::vec3& lo, const glm::vec3& hi, const glm::mat4& m) {
  for (int i = 0; i < 8; ++i) {
    const glm::vec3 corner((i & 1) ? hi.x : lo.x, (i & 2) ? hi.y : lo.y, (i & 4) ? hi.z : lo.z);
    Add(glm::vec3(m * glm::vec4(corner, 1.0f)));
  }
}

void OrbitCamera::Frame(const Bounds& bounds, float aspect, glm::mat4* view,
                        glm::mat4* projection) const {
  glm::vec3 center(0.0f);
  float radius = 1.0f;
  if (!bounds.empty) {
    center = 0.5f * (bounds.min + bounds.max);
    radius = std::max(0.5f * glm::length(bounds.max - bounds.min), 1e-4f);
  }
  // Fit the bounding sphere into the narrower of the two fields of view.
  const float fov_x = 2.0f * std::atan(std::tan(0.5f * fov_y) * aspect);
  const float half = 0.5f * std::min(fov_y, fov_x);
  const float distance = zoom * radius / std::sin(half);
  const glm::vec3 direction(std::cos(pitch) * std::sin(yaw), std::sin(pitch),
                            std::cos(pitch) * std::cos(yaw));
  const glm::vec3 eye = center + distance * direction;
  *view = glm::lookAt(eye, center, glm::vec3(0.0f, 1.0f, 0.0f));
  const float near_plane = std::max(distance - 2.0f * radius, distance * 0.02f);
  const float far_plane = distance + 2.0f * radius;
  *projection = glm::perspective(fov_y, aspect, near_plane, far_plane);
}

glm::mat4 GridPlacement(const glm::mat4& model, int index, int count, float spacing) {
  if (count <= 1) return model;
  const int columns = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(count))));
  const int rows = (count + columns - 1) / columns;
  const int col = index % columns, row = index / columns;
  glm::mat4 placed = model;
  placed[3].x = (static_cast<float>(col) - 0.5f * static_cast<float>(columns - 1)) * spacing;
  placed[3].z = (static_cast<float>(row) - 0.5f * static_cast<float>(rows - 1)) * spacing;
  return placed;
}

bool WriteFrameJson(const std::filesystem::path& path, uint64_t tick, const glm::mat4& view,
                    const glm::mat4& projection, std::span<const std::string> entities,
                    std::string* error) {
  nlohmann::json out;
  out["tick"] = tick;
  auto matrix = [](const glm::mat4& m) {
    nlohmann::json a = nlohmann::json::array();
    for (int c = 0; c < 4; ++c) {
      for (int r = 0; r < 4; ++r) a.push_back(static_cast<double>(m[c][r]));
    }
    return a;
  };
  out["view"] = matrix(view);
  out["proj"] = matrix(projection);
  out["entities"] = nlohmann::json::array();
  for (const std::string& id : entities) out["entities"].push_back(id);
  std::ofstream file(path);
  file << out.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
  if (!file.good()) {
    *error = "cannot write " + path.string();
    return false;
  }
  return true;
}

}  // namespace posecast::view
