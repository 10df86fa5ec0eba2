// A small glTF built in memory for tests (shared by the importer's tests and the command-line
// tests that need a file with a particular flaw): one buffer, one bufferView per accessor, and
// Base(), a two-joint skinned triangle with one rotation animation.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace posecast::testing::gltf {

using Json = nlohmann::json;

inline std::string Base64(const std::vector<uint8_t>& bytes) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < bytes.size(); i += 3) {
    const uint32_t n = (uint32_t{bytes[i]} << 16) |
                       (i + 1 < bytes.size() ? uint32_t{bytes[i + 1]} << 8 : 0) |
                       (i + 2 < bytes.size() ? uint32_t{bytes[i + 2]} : 0);
    out += kAlphabet[(n >> 18) & 63];
    out += kAlphabet[(n >> 12) & 63];
    out += i + 1 < bytes.size() ? kAlphabet[(n >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? kAlphabet[n & 63] : '=';
  }
  return out;
}

// A glTF under construction: one binary buffer, one bufferView per accessor.
struct TestFile {
  Json json = {{"asset", {{"version", "2.0"}}}};
  std::vector<uint8_t> bin;

  template <typename T>
  int AddAccessor(const std::vector<T>& data, int component_type, const char* type, int count,
                  bool normalized = false) {
    while (bin.size() % 4 != 0) bin.push_back(0);
    const size_t offset = bin.size();
    const auto* p = reinterpret_cast<const uint8_t*>(data.data());
    bin.insert(bin.end(), p, p + data.size() * sizeof(T));
    json["bufferViews"].push_back(
        {{"buffer", 0}, {"byteOffset", offset}, {"byteLength", data.size() * sizeof(T)}});
    Json a = {{"bufferView", json["bufferViews"].size() - 1},
              {"componentType", component_type},
              {"count", count},
              {"type", type}};
    if (normalized) a["normalized"] = true;
    json["accessors"].push_back(a);
    return static_cast<int>(json["accessors"].size()) - 1;
  }

  std::string Text() const {
    Json j = json;
    j["buffers"] = Json::array({{{"byteLength", bin.size()},
                                 {"uri", "data:application/octet-stream;base64," + Base64(bin)}}});
    return j.dump();
  }

  std::vector<uint8_t> Glb() const {
    Json j = json;
    j["buffers"] = Json::array({{{"byteLength", bin.size()}}});
    std::string text = j.dump();
    while (text.size() % 4 != 0) text += ' ';
    std::vector<uint8_t> padded = bin;
    while (padded.size() % 4 != 0) padded.push_back(0);
    std::vector<uint8_t> out;
    auto u32 = [&](uint32_t v) {
      for (int i = 0; i < 4; ++i) out.push_back(static_cast<uint8_t>(v >> (8 * i)));
    };
    u32(0x46546C67);
    u32(2);
    u32(static_cast<uint32_t>(12 + 8 + text.size() + 8 + padded.size()));
    u32(static_cast<uint32_t>(text.size()));
    u32(0x4E4F534A);
    out.insert(out.end(), text.begin(), text.end());
    u32(static_cast<uint32_t>(padded.size()));
    u32(0x004E4942);
    out.insert(out.end(), padded.begin(), padded.end());
    return out;
  }
};

inline constexpr int kFloat = 5126, kUnsignedByte = 5121, kShort = 5122, kUnsignedShort = 5123;

// The raw data of the base file, editable before building.
struct Data {
  std::vector<float> positions = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  std::vector<uint8_t> joints = {0, 1, 0, 0, 0, 1, 0, 0, 1, 0, 0, 0};
  std::vector<float> weights = {0.5f, 0.5f, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0};
  std::vector<float> inverse_binds = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0,  0, 1,
                                      1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, -1, 0, 1};
  std::vector<float> times = {0.0f, 1.0f};
  std::vector<float> rotations = {0, 0, 0, 1, 0, 0, 0.70710678f, 0.70710678f};
};

// nodes: 0 = skinned mesh, 1 = root joint (child 2), 2 = joint. Accessors: 0 POSITION,
// 1 JOINTS_0, 2 WEIGHTS_0, 3 inverse binds, 4 key times, 5 rotations.
inline TestFile Base(const Data& d = Data()) {
  TestFile f;
  f.AddAccessor(d.positions, kFloat, "VEC3", static_cast<int>(d.positions.size() / 3));
  f.AddAccessor(d.joints, kUnsignedByte, "VEC4", static_cast<int>(d.joints.size() / 4));
  f.AddAccessor(d.weights, kFloat, "VEC4", static_cast<int>(d.weights.size() / 4));
  f.AddAccessor(d.inverse_binds, kFloat, "MAT4", static_cast<int>(d.inverse_binds.size() / 16));
  f.AddAccessor(d.times, kFloat, "SCALAR", static_cast<int>(d.times.size()));
  f.AddAccessor(d.rotations, kFloat, "VEC4", static_cast<int>(d.rotations.size() / 4));
  f.json["meshes"] = Json::array(
      {{{"primitives", {{{"attributes", {{"POSITION", 0}, {"JOINTS_0", 1}, {"WEIGHTS_0", 2}}}}}}}});
  f.json["nodes"] = Json::array({{{"name", "mesh"}, {"mesh", 0}, {"skin", 0}},
                                 {{"name", "root"}, {"children", {2}}},
                                 {{"name", "tip"}, {"translation", {0, 1, 0}}}});
  f.json["scenes"] = Json::array({{{"nodes", {0, 1}}}});
  f.json["scene"] = 0;
  f.json["skins"] = Json::array({{{"joints", {1, 2}}, {"inverseBindMatrices", 3}}});
  f.json["animations"] = Json::array(
      {{{"name", "bend"},
        {"samplers", {{{"input", 4}, {"output", 5}, {"interpolation", "LINEAR"}}}},
        {"channels", {{{"sampler", 0}, {"target", {{"node", 2}, {"path", "rotation"}}}}}}}});
  return f;
}

}  // namespace posecast::testing::gltf
