#include "anim/import/gltf_mesh.h"

#include <cmath>

#include "anim/import/gltf_accessor.h"

namespace posecast::anim::import::detail {
namespace {

// A vertex whose weights sum this far from 1 is reported (then renormalised anyway).
constexpr double kWeightSumTolerance = 2e-3;

bool ReadVec3(const Document& doc, int index, const std::string& context, uint64_t expected_count,
              std::vector<glm::vec3>* out, std::string* error) {
  Accessor a;
  if (!ReadAccessor(doc, index, context, &a, error)) return false;
  if (a.components != 3) {
    *error = context + ": expected a VEC3 accessor";
    return false;
  }
  if (expected_count != 0 && a.count != expected_count) {
    *error = context + ": " + std::to_string(a.count) + " elements, POSITION has " +
             std::to_string(expected_count);
    return false;
  }
  out->resize(a.count);
  for (uint64_t i = 0; i < a.count; ++i) {
    (*out)[i] = glm::vec3(static_cast<float>(a.values[3 * i]), static_cast<float>(a.values[3 * i + 1]),
                          static_cast<float>(a.values[3 * i + 2]));
  }
  return true;
}

bool ReadPrimitive(const Document& doc, const Json& p, const std::string& path, Primitive* out,
                   size_t* num_targets, std::vector<std::string>* warnings, std::string* error) {
  if (!p.is_object()) {
    *error = path + ": not an object";
    return false;
  }
  const Json* attributes = nullptr;
  if (!ReadObject(p, "attributes", path, true, &attributes, error)) return false;
  const std::string apath = Path(path, "attributes");
  const size_t accessors = AccessorCount(doc);
  // Every attribute must be a valid accessor index, including ones we do not use.
  for (auto it = attributes->begin(); it != attributes->end(); ++it) {
    int unused = -1;
    if (!ReadIndex(*attributes, it.key().c_str(), apath, true, accessors, "accessors", &unused,
                   error)) {
      return false;
    }
  }
  int position = -1;
  if (!ReadIndex(*attributes, "POSITION", apath, false, accessors, "accessors", &position, error)) {
    return false;
  }
  uint64_t vertices = 0;
  if (position >= 0) {
    if (!ReadVec3(doc, position, Path(apath, "POSITION"), 0, &out->positions, error)) return false;
    vertices = out->positions.size();
    out->min = out->max = out->positions[0];
    for (const glm::vec3& v : out->positions) {
      out->min = glm::min(out->min, v);
      out->max = glm::max(out->max, v);
    }
  }
  int normal = -1;
  if (!ReadIndex(*attributes, "NORMAL", apath, false, accessors, "accessors", &normal, error)) {
    return false;
  }
  if (normal >= 0 && !ReadVec3(doc, normal, Path(apath, "NORMAL"), vertices, &out->normals, error)) {
    return false;
  }

  for (int set = 0;; ++set) {
    const std::string jname = "JOINTS_" + std::to_string(set);
    const std::string wname = "WEIGHTS_" + std::to_string(set);
    const bool has_joints = Member(*attributes, jname.c_str()) != nullptr;
    const bool has_weights = Member(*attributes, wname.c_str()) != nullptr;
    if (!has_joints && !has_weights) break;
    if (has_joints != has_weights) {
      *error = Path(apath, has_joints ? jname.c_str() : wname.c_str()) + ": has no matching " +
               (has_joints ? wname : jname);
      return false;
    }
    const std::string jpath = Path(apath, jname.c_str());
    const std::string wpath = Path(apath, wname.c_str());
    Accessor j, w;
    if (!ReadAccessor(doc, (*attributes)[jname].get<int>(), jpath, &j, error) ||
        !ReadAccessor(doc, (*attributes)[wname].get<int>(), wpath, &w, error)) {
      return false;
    }
    if (j.components != 4 || (j.component_type != kUnsignedByte &&
                              j.component_type != kUnsignedShort) || j.normalized) {
      *error = jpath + ": expected VEC4 of unsigned byte or unsigned short";
      return false;
    }
    if (w.components != 4 || (w.component_type != kFloat && !w.normalized)) {
      *error = wpath + ": expected VEC4 of float or normalised unsigned byte / short";
      return false;
    }
    if (j.count != vertices || w.count != vertices) {
      *error = (j.count != vertices ? jpath : wpath) + ": " +
               std::to_string(j.count != vertices ? j.count : w.count) + " elements, POSITION has " +
               std::to_string(vertices);
      return false;
    }
    std::vector<std::array<uint32_t, 4>> joints(vertices);
    std::vector<glm::vec4> weights(vertices);
    for (uint64_t v = 0; v < vertices; ++v) {
      for (int k = 0; k < 4; ++k) {
        joints[v][k] = static_cast<uint32_t>(j.values[4 * v + k]);
        if (w.values[4 * v + k] < 0.0) {
          *error = wpath + ": vertex " + std::to_string(v) + " has a negative weight";
          return false;
        }
        weights[v][k] = static_cast<float>(w.values[4 * v + k]);
      }
    }
    out->joints.push_back(std::move(joints));
    out->weights.push_back(std::move(weights));
  }
  if (!out->weights.empty()) {
    uint64_t off = 0, zero = 0;
    for (uint64_t v = 0; v < vertices; ++v) {
      double sum = 0.0;
      for (const auto& set : out->weights) {
        for (int k = 0; k < 4; ++k) sum += set[v][k];
      }
      if (sum == 0.0) {
        ++zero;
        continue;
      }
      if (std::fabs(sum - 1.0) > kWeightSumTolerance) ++off;
      for (auto& set : out->weights) set[v] = set[v] / static_cast<float>(sum);
    }
    if (off > 0) {
      warnings->push_back(apath + ": " + std::to_string(off) +
                          " vertices have weights not summing to 1 (renormalised)");
    }
    if (zero > 0) {
      warnings->push_back(apath + ": " + std::to_string(zero) +
                          " vertices have all weights zero (they do not follow any joint)");
    }
  }

  int indices = -1;
  if (!ReadIndex(p, "indices", path, false, accessors, "accessors", &indices, error)) return false;
  if (indices >= 0) {
    const std::string ipath = Path(path, "indices");
    Accessor a;
    if (!ReadAccessor(doc, indices, ipath, &a, error)) return false;
    if (a.components != 1 || a.normalized ||
        (a.component_type != kUnsignedByte && a.component_type != kUnsignedShort &&
         a.component_type != kUnsignedInt)) {
      *error = ipath + ": expected SCALAR of unsigned byte, short or int";
      return false;
    }
    out->indices.resize(a.count);
    for (uint64_t i = 0; i < a.count; ++i) {
      if (a.values[i] >= static_cast<double>(vertices)) {
        *error = ipath + ": index " + std::to_string(i) + " = " +
                 std::to_string(static_cast<uint64_t>(a.values[i])) + " is not below the " +
                 std::to_string(vertices) + " vertices";
        return false;
      }
      out->indices[i] = static_cast<uint32_t>(a.values[i]);
    }
  }

  const Json* targets = nullptr;
  if (!ReadArray(p, "targets", path, false, &targets, error)) return false;
  *num_targets = targets == nullptr ? 0 : targets->size();
  for (size_t t = 0; t < *num_targets; ++t) {
    const std::string tpath = Path(Path(path, "targets"), t);
    const Json& target = (*targets)[t];
    if (!target.is_object()) {
      *error = tpath + ": not an object";
      return false;
    }
    int tp = -1, tn = -1;
    if (!ReadIndex(target, "POSITION", tpath, false, accessors, "accessors", &tp, error) ||
        !ReadIndex(target, "NORMAL", tpath, false, accessors, "accessors", &tn, error)) {
      return false;
    }
    out->target_positions.emplace_back();
    out->target_normals.emplace_back();
    if (tp >= 0 && !ReadVec3(doc, tp, Path(tpath, "POSITION"), vertices,
                             &out->target_positions.back(), error)) {
      return false;
    }
    if (tn >= 0 && !ReadVec3(doc, tn, Path(tpath, "NORMAL"), vertices, &out->target_normals.back(),
                             error)) {
      return false;
    }
  }
  return true;
}

}  // namespace

bool ReadMeshes(const Document& doc, std::vector<Mesh>* meshes, std::vector<std::string>* warnings,
                std::string* error) {
  size_t count = 0;
  if (!TopLevelCount(doc.root, "meshes", &count, error)) return false;
  meshes->resize(count);
  for (size_t m = 0; m < count; ++m) {
    const std::string path = Path("meshes", m);
    const Json& mesh = Element(doc.root, "meshes", m);
    Mesh& out = (*meshes)[m];
    if (!mesh.is_object()) {
      *error = path + ": not an object";
      return false;
    }
    out.name = IndexName(m);
    if (!ReadString(mesh, "name", path, false, &out.name, error)) return false;
    const Json* primitives = nullptr;
    if (!ReadArray(mesh, "primitives", path, true, &primitives, error)) return false;
    if (primitives->empty()) {
      *error = path + ".primitives: must not be empty";
      return false;
    }
    size_t targets = 0;
    for (size_t p = 0; p < primitives->size(); ++p) {
      const std::string ppath = Path(Path(path, "primitives"), p);
      size_t primitive_targets = 0;
      out.primitives.emplace_back();
      if (!ReadPrimitive(doc, (*primitives)[p], ppath, &out.primitives.back(), &primitive_targets,
                         warnings, error)) {
        return false;
      }
      if (p > 0 && primitive_targets != targets) {
        *error = ppath + ".targets: " + std::to_string(primitive_targets) +
                 " morph targets, primitives[0] has " + std::to_string(targets);
        return false;
      }
      targets = primitive_targets;
    }
    std::vector<double> weights;
    if (!ReadNumbers(mesh, "weights", path, 0, &weights, error)) return false;
    if (Member(mesh, "weights") != nullptr && weights.size() != targets) {
      *error = path + ".weights: " + std::to_string(weights.size()) + " weights for " +
               std::to_string(targets) + " morph targets";
      return false;
    }
    out.default_weights.assign(targets, 0.0f);
    for (size_t i = 0; i < weights.size(); ++i) out.default_weights[i] = static_cast<float>(weights[i]);
    // Target names by the common convention mesh.extras.targetNames (glTF has no core field);
    // anything else there is the author's business, so it is ignored with a warning.
    const Json* extras = Member(mesh, "extras");
    const Json* names =
        extras != nullptr && extras->is_object() ? Member(*extras, "targetNames") : nullptr;
    if (names != nullptr) {
      bool ok = names->is_array() && names->size() == targets;
      for (size_t i = 0; ok && i < names->size(); ++i) ok = (*names)[i].is_string();
      if (ok) {
        for (const Json& n : *names) out.target_names.push_back(n.get<std::string>());
      } else {
        warnings->push_back(path + ".extras.targetNames: not " + std::to_string(targets) +
                            " strings (morph target names ignored)");
      }
    }
  }
  return true;
}

}  // namespace posecast::anim::import::detail
