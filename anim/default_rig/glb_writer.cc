#include "anim/default_rig/glb_writer.h"

#include <algorithm>
#include <cstring>
#include <limits>
#include <string>

#include <nlohmann/json.hpp>

namespace posecast::default_rig {
namespace {

using Json = nlohmann::ordered_json;  // keeps insertion order: a fixed key order in the file

constexpr int kFloat = 5126;
constexpr int kUnsignedByte = 5121;
constexpr int kUnsignedShort = 5123;
constexpr int kArrayBuffer = 34962;
constexpr int kElementArrayBuffer = 34963;

// Little-endian byte sink, independent of the host's byte order.
class Bin {
 public:
  void U8(uint8_t v) { bytes_.push_back(v); }
  void U16(uint16_t v) {
    U8(static_cast<uint8_t>(v & 0xFF));
    U8(static_cast<uint8_t>(v >> 8));
  }
  void U32(uint32_t v) {
    for (int s = 0; s < 32; s += 8) U8(static_cast<uint8_t>((v >> s) & 0xFF));
  }
  void F32(float f) {
    uint32_t bits = 0;
    std::memcpy(&bits, &f, sizeof(bits));
    U32(bits);
  }
  void Align4(uint8_t pad) {
    while (bytes_.size() % 4 != 0) U8(pad);
  }
  size_t size() const { return bytes_.size(); }
  std::vector<uint8_t>& bytes() { return bytes_; }

 private:
  std::vector<uint8_t> bytes_;
};

class Builder {
 public:
  // Adds a buffer view over `bin` bytes written by `write`; returns its index.
  template <typename WriteFn>
  int View(int target, WriteFn write) {
    bin_.Align4(0);
    const size_t offset = bin_.size();
    write(bin_);
    Json view = Json::object();
    view["buffer"] = 0;
    view["byteOffset"] = offset;
    view["byteLength"] = bin_.size() - offset;
    if (target != 0) view["target"] = target;
    views_.push_back(std::move(view));
    return static_cast<int>(views_.size() - 1);
  }

  int Accessor(int view, int component, size_t count, const char* type, Json min = nullptr,
               Json max = nullptr) {
    Json a = Json::object();
    a["bufferView"] = view;
    a["componentType"] = component;
    a["count"] = count;
    a["type"] = type;
    if (!min.is_null()) a["min"] = std::move(min);
    if (!max.is_null()) a["max"] = std::move(max);
    accessors_.push_back(std::move(a));
    return static_cast<int>(accessors_.size() - 1);
  }

  // Float accessor of `width` components per element with exact min/max of the stored floats.
  int Floats(const std::vector<float>& values, size_t width, const char* type, int target,
             bool bounds) {
    const int view = View(target, [&](Bin& b) {
      for (float v : values) b.F32(v);
    });
    Json min = nullptr, max = nullptr;
    if (bounds) {
      std::vector<float> lo(width, std::numeric_limits<float>::max());
      std::vector<float> hi(width, std::numeric_limits<float>::lowest());
      for (size_t i = 0; i < values.size(); ++i) {
        lo[i % width] = std::min(lo[i % width], values[i]);
        hi[i % width] = std::max(hi[i % width], values[i]);
      }
      min = Json::array();
      max = Json::array();
      for (size_t i = 0; i < width; ++i) {
        min.push_back(static_cast<double>(lo[i]));
        max.push_back(static_cast<double>(hi[i]));
      }
    }
    return Accessor(view, kFloat, values.size() / width, type, std::move(min), std::move(max));
  }

  Json TakeViews() { return Json(std::move(views_)); }
  Json TakeAccessors() { return Json(std::move(accessors_)); }
  Bin& bin() { return bin_; }

 private:
  Bin bin_;
  std::vector<Json> views_;
  std::vector<Json> accessors_;
};

std::vector<float> Flatten(const std::vector<glm::vec3>& v) {
  std::vector<float> out;
  out.reserve(v.size() * 3);
  for (const glm::vec3& p : v) out.insert(out.end(), {p.x, p.y, p.z});
  return out;
}

Json Vec(std::initializer_list<double> values) {
  Json a = Json::array();
  for (double v : values) a.push_back(v);
  return a;
}

}  // namespace

std::vector<uint8_t> WriteGlb(const RawCharacter& c) {
  Builder b;
  const RawMesh& mesh = c.mesh;

  // Mesh data.
  const int positions = b.Floats(Flatten(mesh.positions), 3, "VEC3", kArrayBuffer, true);
  const int normals = b.Floats(Flatten(mesh.normals), 3, "VEC3", kArrayBuffer, false);
  const int joints_view = b.View(kArrayBuffer, [&](Bin& bin) {
    for (const auto& j : mesh.joints) {
      for (uint8_t v : j) bin.U8(v);
    }
  });
  const int joints = b.Accessor(joints_view, kUnsignedByte, mesh.joints.size(), "VEC4");
  std::vector<float> weight_values;
  for (const auto& w : mesh.weights) weight_values.insert(weight_values.end(), w.begin(), w.end());
  const int weights = b.Floats(weight_values, 4, "VEC4", kArrayBuffer, false);
  const int indices_view = b.View(kElementArrayBuffer, [&](Bin& bin) {
    for (uint16_t i : mesh.indices) bin.U16(i);
  });
  const int indices = b.Accessor(indices_view, kUnsignedShort, mesh.indices.size(), "SCALAR");
  std::vector<int> targets;
  for (const RawMorphTarget& t : mesh.targets) {
    targets.push_back(b.Floats(Flatten(t.position_deltas), 3, "VEC3", kArrayBuffer, true));
  }
  std::vector<float> ibm_values;
  for (const glm::mat4& m : c.inverse_binds) {
    for (int col = 0; col < 4; ++col) {
      for (int row = 0; row < 4; ++row) ibm_values.push_back(m[col][row]);
    }
  }
  const int ibms = b.Floats(ibm_values, 16, "MAT4", 0, false);

  // Nodes: the joints in order, then the skinned mesh node (at the scene root, no transform,
  // as the spec asks of skinned meshes).
  Json nodes = Json::array();
  for (size_t j = 0; j < c.joints.size(); ++j) {
    const RawJoint& joint = c.joints[j];
    Json node = Json::object();
    node["name"] = joint.name;
    Json children = Json::array();
    for (size_t k = 0; k < c.joints.size(); ++k) {
      if (c.joints[k].parent == static_cast<int>(j)) children.push_back(k);
    }
    if (!children.empty()) node["children"] = std::move(children);
    const glm::quat r(joint.rotation);
    const glm::vec3 t(joint.translation);
    node["rotation"] = Vec({r.x, r.y, r.z, r.w});
    node["translation"] = Vec({t.x, t.y, t.z});
    nodes.push_back(std::move(node));
  }
  {
    Json node = Json::object();
    node["name"] = "body";
    node["mesh"] = 0;
    node["skin"] = 0;
    nodes.push_back(std::move(node));
  }

  Json scene_nodes = Json::array();
  for (size_t j = 0; j < c.joints.size(); ++j) {
    if (c.joints[j].parent < 0) scene_nodes.push_back(j);
  }
  scene_nodes.push_back(c.mesh_node);

  Json primitive = Json::object();
  primitive["attributes"] = Json::object();
  primitive["attributes"]["POSITION"] = positions;
  primitive["attributes"]["NORMAL"] = normals;
  primitive["attributes"]["JOINTS_0"] = joints;
  primitive["attributes"]["WEIGHTS_0"] = weights;
  primitive["indices"] = indices;
  primitive["mode"] = 4;
  Json target_list = Json::array();
  Json target_names = Json::array();
  Json default_weights = Json::array();
  for (size_t t = 0; t < targets.size(); ++t) {
    Json target = Json::object();
    target["POSITION"] = targets[t];
    target_list.push_back(std::move(target));
    target_names.push_back(mesh.targets[t].name);
    default_weights.push_back(0.0);
  }
  if (!targets.empty()) primitive["targets"] = std::move(target_list);
  Json gltf_mesh = Json::object();
  gltf_mesh["name"] = "body";
  gltf_mesh["primitives"] = Json::array({std::move(primitive)});
  if (!targets.empty()) {
    gltf_mesh["weights"] = std::move(default_weights);
    gltf_mesh["extras"] = Json::object();
    gltf_mesh["extras"]["targetNames"] = std::move(target_names);
  }

  Json skin = Json::object();
  skin["name"] = "default";
  skin["inverseBindMatrices"] = ibms;
  skin["skeleton"] = 0;
  Json skin_joints = Json::array();
  for (size_t j = 0; j < c.joints.size(); ++j) skin_joints.push_back(j);
  skin["joints"] = std::move(skin_joints);

  Json animations = Json::array();
  for (const RawClip& clip : c.clips) {
    const int input = b.Floats(clip.times, 1, "SCALAR", 0, true);
    Json channels = Json::array();
    Json samplers = Json::array();
    for (const RawChannel& ch : clip.channels) {
      const char* path = ch.path == RawPath::kTranslation ? "translation"
                         : ch.path == RawPath::kRotation  ? "rotation"
                                                          : "weights";
      const size_t width = ch.path == RawPath::kTranslation ? 3
                           : ch.path == RawPath::kRotation  ? 4
                                                            : 1;
      const char* type = width == 3 ? "VEC3" : width == 4 ? "VEC4" : "SCALAR";
      const int output = b.Floats(ch.values, width, type, 0, false);
      Json sampler = Json::object();
      sampler["input"] = input;
      sampler["interpolation"] = "LINEAR";
      sampler["output"] = output;
      Json channel = Json::object();
      channel["sampler"] = samplers.size();
      channel["target"] = Json::object();
      channel["target"]["node"] = ch.node;
      channel["target"]["path"] = path;
      samplers.push_back(std::move(sampler));
      channels.push_back(std::move(channel));
    }
    Json anim = Json::object();
    anim["name"] = clip.name;
    anim["channels"] = std::move(channels);
    anim["samplers"] = std::move(samplers);
    Json extras = Json::object();
    extras["loop"] = true;
    if (clip.speed_mps > 0.0) {
      extras["speed_mps"] = clip.speed_mps;
      extras["locomotion"] = "root_motion";  // the root joint moves +Z at speed_mps
      extras["forward"] = Vec({0.0, 0.0, 1.0});
      Json contacts = Json::array();
      for (const RawContact& contact : clip.contacts) {
        Json w = Json::object();
        w["joint"] = contact.joint;
        w["start"] = static_cast<double>(static_cast<float>(contact.start));
        w["end"] = static_cast<double>(static_cast<float>(contact.end));
        contacts.push_back(std::move(w));
      }
      extras["contacts"] = std::move(contacts);
    }
    anim["extras"] = std::move(extras);
    animations.push_back(std::move(anim));
  }

  b.bin().Align4(0);
  Json gltf = Json::object();
  gltf["asset"] = Json::object();
  gltf["asset"]["version"] = "2.0";
  gltf["asset"]["generator"] = "posecast default_rig";
  gltf["scene"] = 0;
  Json scene = Json::object();
  scene["name"] = "default";
  scene["nodes"] = std::move(scene_nodes);
  gltf["scenes"] = Json::array({std::move(scene)});
  gltf["nodes"] = std::move(nodes);
  gltf["meshes"] = Json::array({std::move(gltf_mesh)});
  gltf["skins"] = Json::array({std::move(skin)});
  gltf["animations"] = std::move(animations);
  gltf["accessors"] = b.TakeAccessors();
  gltf["bufferViews"] = b.TakeViews();
  Json buffer = Json::object();
  buffer["byteLength"] = b.bin().size();
  gltf["buffers"] = Json::array({std::move(buffer)});

  std::string json_text = gltf.dump();
  while (json_text.size() % 4 != 0) json_text.push_back(' ');
  std::vector<uint8_t>& bin = b.bin().bytes();

  Bin glb;
  glb.U32(0x46546C67);  // "glTF"
  glb.U32(2);
  glb.U32(static_cast<uint32_t>(12 + 8 + json_text.size() + 8 + bin.size()));
  glb.U32(static_cast<uint32_t>(json_text.size()));
  glb.U32(0x4E4F534A);  // "JSON"
  for (char ch : json_text) glb.U8(static_cast<uint8_t>(ch));
  glb.U32(static_cast<uint32_t>(bin.size()));
  glb.U32(0x004E4942);  // "BIN\0"
  for (uint8_t byte : bin) glb.U8(byte);
  return std::move(glb.bytes());
}

}  // namespace posecast::default_rig
