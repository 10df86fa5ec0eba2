// Nodes, scenes, skins and animations: from the checked document to runtime skeletons/clips.
#include "anim/import/gltf_import.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <glm/gtc/quaternion.hpp>
#include <iterator>
#include <map>
#include <set>

#include "anim/import/gltf_accessor.h"
#include "anim/import/gltf_document.h"
#include "anim/import/gltf_mesh.h"

namespace posecast::anim::import {
namespace {

using detail::Accessor;
using detail::Document;
using detail::Json;
using detail::Path;

// A quaternion this far from unit length is reported (then renormalised anyway).
constexpr double kUnitTolerance = 1e-3;
// Files larger than this are refused outright.
constexpr uintmax_t kMaxFileBytes = uintmax_t{1} << 31;

struct Node {
  std::string name;
  int parent = -1;
  int mesh = -1;
  int skin = -1;
  std::vector<int> children;
  Transform rest;
  std::vector<double> weights;
};

// One channel with its sampler's data, in runtime form.
struct Channel {
  int node = -1;
  TrackPath path = TrackPath::kTranslation;
  Interpolation interpolation = Interpolation::kLinear;
  int width = 3;
  std::vector<float> times;
  std::vector<float> values;
};

struct Animation {
  std::string name;
  float start = 0.0f;
  float end = 0.0f;
  std::vector<Channel> channels;
};

struct Importer {
  Document doc;
  std::vector<Node> nodes;
  std::vector<int> order;  // all nodes, parents-first (depth-first from roots in index order)
  std::vector<Mesh> meshes;
  std::vector<Animation> animations;
  std::vector<std::string>* warnings = nullptr;
  std::set<int> warned_rotations;  // accessors already reported as not unit length
  std::string error;

  bool Fail(const std::string& message) {
    error = message;
    return false;
  }

  // Matrix nodes are decomposed into TRS (glTF requires them to be decomposable).
  static Transform Decompose(const std::vector<double>& m) {
    glm::mat4 matrix;
    for (int c = 0; c < 4; ++c) {
      for (int r = 0; r < 4; ++r) matrix[c][r] = static_cast<float>(m[static_cast<size_t>(c * 4 + r)]);
    }
    Transform t;
    t.translation = glm::vec3(matrix[3]);
    glm::vec3 axes[3] = {glm::vec3(matrix[0]), glm::vec3(matrix[1]), glm::vec3(matrix[2])};
    t.scale = glm::vec3(glm::length(axes[0]), glm::length(axes[1]), glm::length(axes[2]));
    if (glm::dot(glm::cross(axes[0], axes[1]), axes[2]) < 0.0f) t.scale.x = -t.scale.x;
    glm::mat3 rotation(1.0f);
    for (int i = 0; i < 3; ++i) {
      if (t.scale[i] != 0.0f) rotation[i] = axes[i] / t.scale[i];
    }
    t.rotation = glm::normalize(glm::quat_cast(rotation));
    return t;
  }

  bool ReadNodes() {
    size_t count = 0;
    if (!detail::TopLevelCount(doc.root, "nodes", &count, &error)) return false;
    size_t mesh_count = 0, skin_count = 0;
    if (!detail::TopLevelCount(doc.root, "meshes", &mesh_count, &error) ||
        !detail::TopLevelCount(doc.root, "skins", &skin_count, &error)) {
      return false;
    }
    nodes.resize(count);
    for (size_t i = 0; i < count; ++i) {
      const std::string path = Path("nodes", i);
      const Json& n = detail::Element(doc.root, "nodes", i);
      Node& node = nodes[i];
      if (!n.is_object()) return Fail(path + ": not an object");
      node.name = detail::IndexName(i);
      if (!detail::ReadString(n, "name", path, false, &node.name, &error) ||
          !detail::ReadIndex(n, "mesh", path, false, mesh_count, "meshes", &node.mesh, &error) ||
          !detail::ReadIndex(n, "skin", path, false, skin_count, "skins", &node.skin, &error)) {
        return false;
      }
      const Json* children = nullptr;
      if (!detail::ReadArray(n, "children", path, false, &children, &error)) return false;
      if (children != nullptr) {
        for (size_t c = 0; c < children->size(); ++c) {
          uint64_t child = 0;
          const Json& value = (*children)[c];
          if (!value.is_number_unsigned() || (child = value.get<uint64_t>()) >= count) {
            return Fail(Path(Path(path, "children"), c) + ": index " + value.dump() +
                        " out of range (" + std::to_string(count) + " nodes)");
          }
          if (child == i) {
            return Fail(Path(Path(path, "children"), c) + ": node " + std::to_string(i) +
                        " is its own child");
          }
          node.children.push_back(static_cast<int>(child));
        }
      }
      std::vector<double> matrix, translation, rotation, scale;
      if (!detail::ReadNumbers(n, "matrix", path, 16, &matrix, &error) ||
          !detail::ReadNumbers(n, "translation", path, 3, &translation, &error) ||
          !detail::ReadNumbers(n, "rotation", path, 4, &rotation, &error) ||
          !detail::ReadNumbers(n, "scale", path, 3, &scale, &error) ||
          !detail::ReadNumbers(n, "weights", path, 0, &node.weights, &error)) {
        return false;
      }
      if (!matrix.empty()) {
        if (!translation.empty() || !rotation.empty() || !scale.empty()) {
          return Fail(path + ": has both matrix and translation/rotation/scale");
        }
        node.rest = Decompose(matrix);
      }
      if (!translation.empty()) {
        node.rest.translation = glm::vec3(translation[0], translation[1], translation[2]);
      }
      if (!scale.empty()) node.rest.scale = glm::vec3(scale[0], scale[1], scale[2]);
      if (!rotation.empty()) {
        const double len = std::sqrt(rotation[0] * rotation[0] + rotation[1] * rotation[1] +
                                     rotation[2] * rotation[2] + rotation[3] * rotation[3]);
        if (len < 1e-6) return Fail(path + ".rotation: zero-length quaternion");
        if (std::fabs(len - 1.0) > kUnitTolerance) {
          warnings->push_back(path + ".rotation: not unit length (renormalised)");
        }
        node.rest.rotation = glm::quat(static_cast<float>(rotation[3] / len),
                                       static_cast<float>(rotation[0] / len),
                                       static_cast<float>(rotation[1] / len),
                                       static_cast<float>(rotation[2] / len));
      }
    }
    // Parents: each node has at most one; then walk up from every node to find cycles.
    for (size_t i = 0; i < count; ++i) {
      for (int child : nodes[i].children) {
        if (nodes[static_cast<size_t>(child)].parent >= 0) {
          return Fail(Path("nodes", i) + ".children: node " + std::to_string(child) +
                      " already has parent " +
                      std::to_string(nodes[static_cast<size_t>(child)].parent) +
                      (nodes[static_cast<size_t>(child)].parent == static_cast<int>(i) ? " (listed twice)" : ""));
        }
        nodes[static_cast<size_t>(child)].parent = static_cast<int>(i);
      }
    }
    // Walk up from each node until a root or an already-checked node: linear overall.
    std::vector<uint8_t> state(count, 0);  // 0 unseen, 1 on the current walk, 2 checked
    std::vector<int> walk;
    for (size_t i = 0; i < count; ++i) {
      walk.clear();
      int at = static_cast<int>(i);
      while (at >= 0 && state[static_cast<size_t>(at)] == 0) {
        state[static_cast<size_t>(at)] = 1;
        walk.push_back(at);
        at = nodes[static_cast<size_t>(at)].parent;
      }
      if (at >= 0 && state[static_cast<size_t>(at)] == 1) {
        return Fail(Path("nodes", i) + ": node hierarchy has a cycle");
      }
      for (int n : walk) state[static_cast<size_t>(n)] = 2;
    }
    // Depth-first from each root, iteratively (hierarchies may be deep).
    order.clear();
    for (size_t r = 0; r < count; ++r) {
      if (nodes[r].parent >= 0) continue;
      std::vector<int> stack{static_cast<int>(r)};
      while (!stack.empty()) {
        const int n = stack.back();
        stack.pop_back();
        order.push_back(n);
        const auto& ch = nodes[static_cast<size_t>(n)].children;
        for (auto it = ch.rbegin(); it != ch.rend(); ++it) stack.push_back(*it);
      }
    }
    return true;
  }

  bool ReadScenes() {
    size_t count = 0;
    if (!detail::TopLevelCount(doc.root, "scenes", &count, &error)) return false;
    int scene = -1;
    if (!detail::ReadIndex(doc.root, "scene", "", false, count, "scenes", &scene, &error)) {
      return false;
    }
    for (size_t s = 0; s < count; ++s) {
      const std::string path = Path("scenes", s);
      const Json& sc = detail::Element(doc.root, "scenes", s);
      if (!sc.is_object()) return Fail(path + ": not an object");
      const Json* roots = nullptr;
      if (!detail::ReadArray(sc, "nodes", path, false, &roots, &error)) return false;
      if (roots == nullptr) continue;
      for (size_t i = 0; i < roots->size(); ++i) {
        const Json& v = (*roots)[i];
        if (!v.is_number_unsigned() || v.get<uint64_t>() >= nodes.size()) {
          return Fail(Path(Path(path, "nodes"), i) + ": index " + v.dump() + " out of range (" +
                      std::to_string(nodes.size()) + " nodes)");
        }
        if (nodes[v.get<size_t>()].parent >= 0) {
          return Fail(Path(Path(path, "nodes"), i) + ": node " + v.dump() + " is not a root");
        }
      }
    }
    return true;
  }

  static bool ParseInterpolation(const std::string& s, Interpolation* out) {
    if (s == "LINEAR") return *out = Interpolation::kLinear, true;
    if (s == "STEP") return *out = Interpolation::kStep, true;
    if (s == "CUBICSPLINE") return *out = Interpolation::kCubicSpline, true;
    return false;
  }

  static bool ParsePath(const std::string& s, TrackPath* out, int* width) {
    if (s == "translation") return *out = TrackPath::kTranslation, *width = 3, true;
    if (s == "rotation") return *out = TrackPath::kRotation, *width = 4, true;
    if (s == "scale") return *out = TrackPath::kScale, *width = 3, true;
    if (s == "weights") return *out = TrackPath::kWeights, *width = 0, true;
    return false;
  }

  bool ReadAnimations() {
    size_t count = 0;
    if (!detail::TopLevelCount(doc.root, "animations", &count, &error)) return false;
    animations.resize(count);
    for (size_t a = 0; a < count; ++a) {
      const std::string path = Path("animations", a);
      const Json& anim = detail::Element(doc.root, "animations", a);
      Animation& out = animations[a];
      if (!anim.is_object()) return Fail(path + ": not an object");
      out.name = detail::IndexName(a);
      const Json* channels = nullptr;
      const Json* samplers = nullptr;
      if (!detail::ReadString(anim, "name", path, false, &out.name, &error) ||
          !detail::ReadArray(anim, "channels", path, true, &channels, &error) ||
          !detail::ReadArray(anim, "samplers", path, true, &samplers, &error)) {
        return false;
      }
      if (channels->empty()) return Fail(path + ".channels: must not be empty");
      if (samplers->empty()) return Fail(path + ".samplers: must not be empty");
      // Decode each sampler once; channels may share one.
      struct Sampler {
        Interpolation interpolation = Interpolation::kLinear;
        std::vector<float> times;
        Accessor output;
        int output_index = -1;  // accessors[] index, named in warnings
      };
      std::vector<Sampler> decoded(samplers->size());
      for (size_t s = 0; s < samplers->size(); ++s) {
        const std::string spath = Path(Path(path, "samplers"), s);
        const Json& sm = (*samplers)[s];
        if (!sm.is_object()) return Fail(spath + ": not an object");
        int input = -1, output = -1;
        std::string interpolation = "LINEAR";
        const size_t accessors = detail::AccessorCount(doc);
        if (!detail::ReadIndex(sm, "input", spath, true, accessors, "accessors", &input, &error) ||
            !detail::ReadIndex(sm, "output", spath, true, accessors, "accessors", &output,
                               &error) ||
            !detail::ReadString(sm, "interpolation", spath, false, &interpolation, &error)) {
          return false;
        }
        Sampler& d = decoded[s];
        d.output_index = output;
        if (!ParseInterpolation(interpolation, &d.interpolation)) {
          return Fail(spath + ".interpolation: unknown interpolation '" + interpolation + "'");
        }
        Accessor in;
        if (!detail::ReadAccessor(doc, input, spath + ".input", &in, &error) ||
            !detail::ReadAccessor(doc, output, spath + ".output", &d.output, &error)) {
          return false;
        }
        if (in.components != 1 || in.component_type != detail::kFloat) {
          return Fail(spath + ".input: key times must be a SCALAR FLOAT accessor");
        }
        d.times.resize(in.count);
        for (uint64_t k = 0; k < in.count; ++k) {
          d.times[k] = static_cast<float>(in.values[k]);
          if (k > 0 && !(d.times[k] > d.times[k - 1])) {
            return Fail(spath + ".input: key times not strictly increasing (key " +
                        std::to_string(k) + ": " + std::to_string(d.times[k]) + " after " +
                        std::to_string(d.times[k - 1]) + ")");
          }
        }
        if (d.interpolation == Interpolation::kCubicSpline && in.count < 2) {
          return Fail(spath + ": CUBICSPLINE needs at least 2 keys, input has " +
                      std::to_string(in.count));
        }
      }
      std::map<std::pair<int, int>, size_t> targeted;  // (node, path) -> channel
      bool first = true;
      for (size_t c = 0; c < channels->size(); ++c) {
        const std::string cpath = Path(Path(path, "channels"), c);
        const Json& ch = (*channels)[c];
        if (!ch.is_object()) return Fail(cpath + ": not an object");
        int sampler = -1;
        const Json* target = nullptr;
        std::string tpath_name;
        if (!detail::ReadIndex(ch, "sampler", cpath, true, samplers->size(), "samplers", &sampler,
                               &error) ||
            !detail::ReadObject(ch, "target", cpath, true, &target, &error) ||
            !detail::ReadString(*target, "path", cpath + ".target", true, &tpath_name, &error)) {
          return false;
        }
        Channel channel;
        if (!ParsePath(tpath_name, &channel.path, &channel.width)) {
          return Fail(cpath + ".target.path: unknown path '" + tpath_name + "'");
        }
        if (!detail::ReadIndex(*target, "node", cpath + ".target", false, nodes.size(), "nodes",
                               &channel.node, &error)) {
          return false;
        }
        if (channel.node < 0) {
          warnings->push_back(cpath + ": no target node (extension targets unsupported); ignored");
          continue;
        }
        const auto key = std::make_pair(channel.node, static_cast<int>(channel.path));
        if (auto it = targeted.find(key); it != targeted.end()) {
          return Fail(cpath + ": node " + std::to_string(channel.node) + " " + tpath_name +
                      " is already animated by channels[" + std::to_string(it->second) + "]");
        }
        targeted[key] = c;
        const Sampler& d = decoded[static_cast<size_t>(sampler)];
        const std::string spath = Path(Path(path, "samplers"), static_cast<size_t>(sampler));
        const Node& node = nodes[static_cast<size_t>(channel.node)];
        if (channel.path == TrackPath::kWeights) {
          const int targets =
              node.mesh >= 0 ? meshes[static_cast<size_t>(node.mesh)].num_targets() : 0;
          if (targets == 0) {
            return Fail(cpath + ": weights target nodes[" + std::to_string(channel.node) +
                        "] has no mesh with morph targets");
          }
          channel.width = targets;
          if (d.output.components != 1) {
            return Fail(spath + ".output: weights must be a SCALAR accessor");
          }
        } else if (d.output.components != channel.width) {
          return Fail(spath + ".output: " + tpath_name + " needs VEC" +
                      std::to_string(channel.width) + " values");
        }
        const uint64_t keys = d.times.size();
        const uint64_t per_key =
            (d.interpolation == Interpolation::kCubicSpline ? 3u : 1u) *
            (channel.path == TrackPath::kWeights ? static_cast<uint64_t>(channel.width) : 1u);
        if (d.output.count != keys * per_key) {
          std::string expected = std::to_string(keys * per_key);
          return Fail(spath + ": input has " + std::to_string(keys) + " keys, output has " +
                      std::to_string(d.output.count) +
                      (per_key == 1 ? std::string() : " (expected " + expected + ")"));
        }
        channel.interpolation = d.interpolation;
        channel.times = d.times;
        channel.values.assign(d.output.values.begin(), d.output.values.end());
        if (channel.path == TrackPath::kRotation) {
          uint64_t off_keys = 0, worst_key = 0;
          double worst = 0.0;  // largest | |q| - 1 |
          const size_t stride = d.interpolation == Interpolation::kCubicSpline ? 3 : 1;
          for (size_t k = 0; k < keys; ++k) {
            // Only values are unit quaternions; cubic-spline tangents are not.
            float* q = &channel.values[(k * stride + (stride == 3 ? 1 : 0)) * 4];
            const double len = std::sqrt(double{q[0]} * q[0] + double{q[1]} * q[1] +
                                         double{q[2]} * q[2] + double{q[3]} * q[3]);
            if (len < 1e-6) {
              return Fail(spath + ".output: rotation key " + std::to_string(k) +
                          " is a zero-length quaternion");
            }
            if (std::fabs(len - 1.0) > kUnitTolerance) {
              ++off_keys;
              if (std::fabs(len - 1.0) > worst) {
                worst = std::fabs(len - 1.0);
                worst_key = k;
              }
            }
            for (int i = 0; i < 4; ++i) q[i] = static_cast<float>(q[i] / len);
          }
          // One line per accessor, however many samplers or channels share it.
          if (off_keys > 0 && warned_rotations.insert(d.output_index).second) {
            char worst_text[32];
            std::snprintf(worst_text, sizeof worst_text, "%.6g", worst);
            warnings->push_back(spath + ".output: accessors[" + std::to_string(d.output_index) +
                                "]: " + std::to_string(off_keys) + " of " + std::to_string(keys) +
                                " rotation keys not unit length (|q| off by up to " + worst_text +
                                " at key " + std::to_string(worst_key) + "; renormalised)");
          }
        }
        if (first || channel.times.front() < out.start) out.start = channel.times.front();
        if (first || channel.times.back() > out.end) out.end = channel.times.back();
        first = false;
        out.channels.push_back(std::move(channel));
      }
    }
    return true;
  }

  // Builds a rig over `include` (closed under parents) with the given joints.
  bool BuildRig(const std::vector<bool>& include, const std::vector<int>& joints,
                const std::vector<glm::mat4>& inverse_binds, int mesh_node, const std::string& path,
                Rig* rig) {
    Skeleton& s = rig->skeleton;
    std::vector<int> slot_of(nodes.size(), -1);
    for (int n : order) {
      if (!include[static_cast<size_t>(n)]) continue;
      if (static_cast<int>(s.parents.size()) >= kMaxSlots) {
        return Fail(path + ": more than " + std::to_string(kMaxSlots) + " nodes in the skeleton");
      }
      const Node& node = nodes[static_cast<size_t>(n)];
      slot_of[static_cast<size_t>(n)] = static_cast<int>(s.parents.size());
      s.parents.push_back(node.parent >= 0
                              ? static_cast<int16_t>(slot_of[static_cast<size_t>(node.parent)])
                              : kNoParent);
      s.names.push_back(node.name);
      s.source_nodes.push_back(n);
      s.rest_pose.push_back(node.rest);
    }
    for (int j : joints) s.joint_slots.push_back(static_cast<int16_t>(slot_of[static_cast<size_t>(j)]));
    s.inverse_binds = inverse_binds;
    rig->mesh_node = mesh_node;
    if (mesh_node >= 0) {
      const Node& node = nodes[static_cast<size_t>(mesh_node)];
      s.mesh_slot = static_cast<int16_t>(slot_of[static_cast<size_t>(mesh_node)]);
      rig->mesh = node.mesh;
      const Mesh& mesh = meshes[static_cast<size_t>(node.mesh)];
      s.rest_morph_weights = mesh.default_weights;
      if (!node.weights.empty()) {
        if (node.weights.size() != mesh.default_weights.size()) {
          return Fail(Path("nodes", static_cast<size_t>(mesh_node)) + ".weights: " +
                      std::to_string(node.weights.size()) + " weights for " +
                      std::to_string(mesh.default_weights.size()) + " morph targets");
        }
        for (size_t i = 0; i < node.weights.size(); ++i) {
          s.rest_morph_weights[i] = static_cast<float>(node.weights[i]);
        }
      }
    }
    if (std::string problem = s.Validate(); !problem.empty()) {
      return Fail(path + ": internal: " + problem);
    }
    for (const Animation& a : animations) {
      Clip clip;
      clip.name = a.name;
      clip.start_time = a.start;
      clip.end_time = a.end;
      for (const Channel& c : a.channels) {
        const int slot = slot_of[static_cast<size_t>(c.node)];
        if (slot < 0) continue;
        Track t;
        t.slot = static_cast<int16_t>(slot);
        t.path = c.path;
        t.interpolation = c.interpolation;
        t.width = static_cast<uint16_t>(c.width);
        t.first_key = static_cast<uint32_t>(clip.times.size());
        t.num_keys = static_cast<uint32_t>(c.times.size());
        t.first_value = static_cast<uint32_t>(clip.values.size());
        clip.times.insert(clip.times.end(), c.times.begin(), c.times.end());
        clip.values.insert(clip.values.end(), c.values.begin(), c.values.end());
        clip.tracks.push_back(t);
      }
      if (std::string problem = clip.Validate(s); !problem.empty()) {
        return Fail(path + ": internal: " + problem);
      }
      rig->clips.push_back(std::move(clip));
    }
    return true;
  }

  bool ReadSkins(Asset* asset) {
    size_t count = 0;
    if (!detail::TopLevelCount(doc.root, "skins", &count, &error)) return false;
    for (size_t s = 0; s < count; ++s) {
      const std::string path = Path("skins", s);
      const Json& skin = detail::Element(doc.root, "skins", s);
      if (!skin.is_object()) return Fail(path + ": not an object");
      const Json* joint_list = nullptr;
      int ibm = -1, skeleton_root = -1;
      if (!detail::ReadArray(skin, "joints", path, true, &joint_list, &error) ||
          !detail::ReadIndex(skin, "inverseBindMatrices", path, false, detail::AccessorCount(doc),
                             "accessors", &ibm, &error) ||
          !detail::ReadIndex(skin, "skeleton", path, false, nodes.size(), "nodes", &skeleton_root,
                             &error)) {
        return false;
      }
      if (joint_list->empty()) return Fail(path + ".joints: must not be empty");
      std::vector<int> joints;
      std::vector<bool> include(nodes.size(), false);
      for (size_t j = 0; j < joint_list->size(); ++j) {
        const Json& v = (*joint_list)[j];
        if (!v.is_number_unsigned() || v.get<uint64_t>() >= nodes.size()) {
          return Fail(Path(Path(path, "joints"), j) + ": " + v.dump() + " is not a node (" +
                      std::to_string(nodes.size()) + " nodes)");
        }
        const int n = v.get<int>();
        if (include[static_cast<size_t>(n)]) {
          return Fail(Path(Path(path, "joints"), j) + ": node " + std::to_string(n) +
                      " is listed twice");
        }
        include[static_cast<size_t>(n)] = true;
        joints.push_back(n);
      }
      std::vector<glm::mat4> inverse_binds(joints.size(), glm::mat4(1.0f));
      if (ibm >= 0) {
        Accessor a;
        if (!detail::ReadAccessor(doc, ibm, path + ".inverseBindMatrices", &a, &error)) {
          return false;
        }
        if (a.components != 16 || a.component_type != detail::kFloat) {
          return Fail(path + ".inverseBindMatrices: must be a MAT4 FLOAT accessor");
        }
        if (a.count < joints.size()) {
          return Fail(path + ".inverseBindMatrices: " + std::to_string(a.count) +
                      " matrices for " + std::to_string(joints.size()) + " joints");
        }
        for (size_t j = 0; j < joints.size(); ++j) {
          for (int e = 0; e < 16; ++e) {
            inverse_binds[j][e / 4][e % 4] = static_cast<float>(a.values[j * 16 + static_cast<size_t>(e)]);
          }
        }
      }
      // The skinned mesh node: lowest-index node with this skin and a mesh.
      int mesh_node = -1;
      for (size_t n = 0; n < nodes.size(); ++n) {
        if (nodes[n].skin != static_cast<int>(s)) continue;
        if (nodes[n].mesh < 0) return Fail(Path("nodes", n) + ": has a skin but no mesh");
        if (mesh_node < 0) mesh_node = static_cast<int>(n);
        // Every primitive skinned by this node needs skin sets indexing within the joints.
        const Mesh& mesh = meshes[static_cast<size_t>(nodes[n].mesh)];
        for (size_t p = 0; p < mesh.primitives.size(); ++p) {
          const Primitive& prim = mesh.primitives[p];
          const std::string ppath = Path(Path(Path("meshes", static_cast<size_t>(nodes[n].mesh)),
                                              "primitives"), p);
          if (prim.joints.empty()) {
            return Fail(ppath + ": skinned by nodes[" + std::to_string(n) +
                        "] but has no JOINTS_0/WEIGHTS_0");
          }
          for (size_t set = 0; set < prim.joints.size(); ++set) {
            for (size_t v = 0; v < prim.joints[set].size(); ++v) {
              for (uint32_t joint : prim.joints[set][v]) {
                if (joint >= joints.size()) {
                  return Fail(ppath + ".attributes.JOINTS_" + std::to_string(set) + ": vertex " +
                              std::to_string(v) + " uses joint " + std::to_string(joint) +
                              ", " + path + " has " + std::to_string(joints.size()) + " joints");
                }
              }
            }
          }
        }
      }
      if (mesh_node >= 0) include[static_cast<size_t>(mesh_node)] = true;
      // Close over ancestors: non-joint ancestors count in world transforms.
      for (size_t n = 0; n < nodes.size(); ++n) {
        if (!include[n]) continue;
        for (int p = nodes[n].parent; p >= 0 && !include[static_cast<size_t>(p)];
             p = nodes[static_cast<size_t>(p)].parent) {
          include[static_cast<size_t>(p)] = true;
        }
      }
      Rig rig;
      rig.skin = static_cast<int>(s);
      if (!BuildRig(include, joints, inverse_binds, mesh_node, path, &rig)) return false;
      asset->skins.push_back(std::move(rig));
    }
    return true;
  }

  bool Run(std::span<const uint8_t> bytes, const std::filesystem::path& base_dir,
           bool allow_external, Asset* asset) {
    warnings = &asset->warnings;
    if (!detail::LoadDocument(bytes, base_dir, allow_external, &doc, &error)) return false;
    asset->warnings.insert(asset->warnings.end(), doc.warnings.begin(), doc.warnings.end());
    // Required extensions we cannot honour make the file unusable; rendering-only ones are fine.
    const Json* required = nullptr;
    if (!detail::ReadArray(doc.root, "extensionsRequired", "", false, &required, &error)) {
      return false;
    }
    if (required != nullptr) {
      for (size_t i = 0; i < required->size(); ++i) {
        const Json& e = (*required)[i];
        const std::string name = e.is_string() ? e.get<std::string>() : e.dump();
        const bool ok = name == "KHR_mesh_quantization" || name.rfind("KHR_materials_", 0) == 0 ||
                        name.rfind("KHR_texture_", 0) == 0 || name == "KHR_lights_punctual" ||
                        name == "EXT_texture_webp";
        if (!ok) return Fail(Path("extensionsRequired", i) + ": unsupported extension " + name);
      }
    }
    // Referenced accessors are checked where they are used (errors name the reference);
    // CheckAllAccessors then covers the unreferenced ones.
    if (!ReadNodes() || !ReadScenes() || !detail::ReadMeshes(doc, &meshes, warnings, &error) ||
        !ReadAnimations()) {
      return false;
    }
    for (size_t n = 0; n < nodes.size(); ++n) {
      if (nodes[n].weights.empty()) continue;
      const int targets =
          nodes[n].mesh >= 0 ? meshes[static_cast<size_t>(nodes[n].mesh)].num_targets() : 0;
      if (static_cast<int>(nodes[n].weights.size()) != targets) {
        return Fail(Path("nodes", n) + ".weights: " + std::to_string(nodes[n].weights.size()) +
                    " weights, its mesh has " + std::to_string(targets) + " morph targets");
      }
    }
    asset->num_nodes = static_cast<int>(nodes.size());
    if (!ReadSkins(asset) || !detail::CheckAllAccessors(doc, &error)) return false;
    if (static_cast<int>(nodes.size()) <= kMaxSlots) {
      std::vector<bool> all(nodes.size(), true);
      asset->nodes.skin = -1;
      if (!BuildRig(all, {}, {}, -1, "nodes", &asset->nodes)) return false;
    } else {
      warnings->push_back("nodes: more than " + std::to_string(kMaxSlots) +
                          " nodes; no node rig built");
    }
    asset->meshes = std::move(meshes);
    return true;
  }
};

}  // namespace

bool ImportMemory(std::span<const uint8_t> bytes, std::string_view display_name,
                  const std::filesystem::path& base_dir, Asset* asset, std::string* error) {
  *asset = Asset{};
  asset->name = std::string(display_name);
  Importer importer;
  bool ok = false;
  try {
    ok = importer.Run(bytes, base_dir, !base_dir.empty(), asset);
  } catch (const std::exception& e) {
    // Only allocation failure can get here; the readers check types before every get<>().
    importer.error = std::string("internal: ") + e.what();
  }
  if (!ok) {
    *error = asset->name + ": " + importer.error;
    *asset = Asset{};
    return false;
  }
  return true;
}

bool ImportFile(const std::filesystem::path& path, Asset* asset, std::string* error) {
  const std::string name = path.filename().string();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    *error = name + ": cannot open '" + path.string() + "' (" +
             (std::filesystem::exists(path, ec) ? "not a regular file" : "no such file") + ")";
    return false;
  }
  const uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec || size > kMaxFileBytes) {
    *error = name + ": cannot read '" + path.string() + "' (size)";
    return false;
  }
  std::ifstream in(path, std::ios::binary);
  std::vector<uint8_t> bytes(static_cast<size_t>(size));
  if (!in || !in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(size))) {
    *error = name + ": cannot read '" + path.string() + "'";
    return false;
  }
  std::filesystem::path base = path.parent_path();
  if (base.empty()) base = ".";
  return ImportMemory(bytes, name, base, asset, error);
}

}  // namespace posecast::anim::import
