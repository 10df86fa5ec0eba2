// Bad input: small glTF files built here, broken one way per test. Each must fail with one
// message naming the file and the glTF path; never crash. Also the accepted-but-unusual cases
// (sparse, normalised integers, byteStride, GLB, quantization) decode correctly.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "anim/import/gltf_import.h"
#include "anim/sampling_job.h"
#include "support/gltf_test_file.h"
#include "test_support.h"

namespace posecast::anim::import {
namespace {

using Json = nlohmann::json;
using ::testing::HasSubstr;

using testing::gltf::Base;
using testing::gltf::Data;
using testing::gltf::kFloat;
using testing::gltf::kShort;
using testing::gltf::kUnsignedByte;
using testing::gltf::kUnsignedShort;
using testing::gltf::TestFile;

bool Import(const std::string& text, Asset* asset, std::string* error) {
  const auto* p = reinterpret_cast<const uint8_t*>(text.data());
  return ImportMemory(std::span<const uint8_t>(p, text.size()), "t.gltf", {}, asset, error);
}

// Expects the import to fail with "t.gltf: <path>..." containing `detail`.
void ExpectError(const std::string& text, const std::string& path, const std::string& detail) {
  Asset asset;
  std::string error;
  EXPECT_FALSE(Import(text, &asset, &error));
  EXPECT_EQ(error.rfind("t.gltf: " + path, 0), 0u) << error;
  EXPECT_THAT(error, HasSubstr(detail));
  EXPECT_EQ(error.find('\n'), std::string::npos) << "one line: " << error;
}

TEST(ImportValid, BaseFileLoads) {
  Asset asset;
  std::string error;
  ASSERT_TRUE(Import(Base().Text(), &asset, &error)) << error;
  ASSERT_EQ(asset.skins.size(), 1u);
  const Skeleton& s = asset.skins[0].skeleton;
  EXPECT_EQ(s.num_joints(), 2);
  EXPECT_EQ(s.num_slots(), 3);  // two joints and the mesh node
  EXPECT_EQ(asset.skins[0].mesh_node, 0);
  EXPECT_EQ(s.names[static_cast<size_t>(s.joint_slots[1])], "tip");
  EXPECT_FLOAT_EQ(s.inverse_binds[1][3][1], -1.0f);
  ASSERT_EQ(asset.skins[0].clips.size(), 1u);
  EXPECT_EQ(asset.skins[0].clips[0].name, "bend");
  EXPECT_TRUE(asset.warnings.empty());
}

TEST(ImportValid, GlbMatchesGltf) {
  const TestFile f = Base();
  const std::vector<uint8_t> glb = f.Glb();
  Asset from_glb, from_text;
  std::string error;
  ASSERT_TRUE(ImportMemory(glb, "t.glb", {}, &from_glb, &error)) << error;
  ASSERT_TRUE(Import(f.Text(), &from_text, &error)) << error;
  EXPECT_EQ(from_glb.skins[0].clips[0].values, from_text.skins[0].clips[0].values);
  EXPECT_EQ(from_glb.meshes[0].primitives[0].positions,
            from_text.meshes[0].primitives[0].positions);
}

TEST(ImportValid, SparseAccessorSubstitutesValues) {
  TestFile f = Base();
  // POSITION gets vertex 2 replaced by (5, 6, 7) through a sparse block.
  const int indices = f.AddAccessor(std::vector<uint16_t>{2, 0}, kUnsignedShort, "SCALAR", 1);
  const int values = f.AddAccessor(std::vector<float>{5, 6, 7}, kFloat, "VEC3", 1);
  f.json["accessors"][0]["sparse"] = {
      {"count", 1},
      {"indices",
       {{"bufferView", f.json["accessors"][indices]["bufferView"]},
        {"componentType", kUnsignedShort}}},
      {"values", {{"bufferView", f.json["accessors"][values]["bufferView"]}}}};
  Asset asset;
  std::string error;
  ASSERT_TRUE(Import(f.Text(), &asset, &error)) << error;
  EXPECT_EQ(asset.meshes[0].primitives[0].positions[2], glm::vec3(5, 6, 7));
  EXPECT_EQ(asset.meshes[0].primitives[0].positions[1], glm::vec3(1, 0, 0));

  f.json["accessors"][0]["sparse"]["count"] = 4;  // more than the accessor's 3 elements
  ExpectError(f.Text(), "meshes[0].primitives[0].attributes.POSITION: accessors[0]",
              "sparse.count");
}

TEST(ImportValid, NormalisedIntegersAndQuantizationRequired) {
  TestFile f = Base();
  // Rotation output as normalised shorts: 32767 -> 1.0, 23170 -> 0.70711.
  f.AddAccessor(std::vector<int16_t>{0, 0, 0, 32767, 0, 0, 23170, 23170}, kShort, "VEC4", 2, true);
  f.json["animations"][0]["samplers"][0]["output"] = 6;
  f.json["extensionsUsed"] = {"KHR_mesh_quantization"};
  f.json["extensionsRequired"] = {"KHR_mesh_quantization"};
  Asset asset;
  std::string error;
  ASSERT_TRUE(Import(f.Text(), &asset, &error)) << error;
  const Clip& clip = asset.skins[0].clips[0];
  ASSERT_EQ(clip.values.size(), 8u);
  EXPECT_FLOAT_EQ(clip.values[3], 1.0f);
  EXPECT_NEAR(clip.values[6], std::sqrt(0.5), 1e-4);

  f.json["extensionsRequired"] = {"KHR_draco_mesh_compression"};
  ExpectError(f.Text(), "extensionsRequired[0]", "unsupported extension");
}

TEST(ImportValid, NormalisedUnsignedByteWeights) {
  TestFile f = Base();
  // WEIGHTS_0 as normalised unsigned bytes: 255 -> 1, 51 + 204 -> 0.2 + 0.8.
  const int a = f.AddAccessor(std::vector<uint8_t>{51, 204, 0, 0, 255, 0, 0, 0, 255, 0, 0, 0},
                              kUnsignedByte, "VEC4", 3, true);
  f.json["meshes"][0]["primitives"][0]["attributes"]["WEIGHTS_0"] = a;
  Asset asset;
  std::string error;
  ASSERT_TRUE(Import(f.Text(), &asset, &error)) << error;
  const auto& w = asset.meshes[0].primitives[0].weights[0];
  EXPECT_FLOAT_EQ(w[0][0], 0.2f);
  EXPECT_FLOAT_EQ(w[0][1], 0.8f);
  EXPECT_FLOAT_EQ(w[1][0], 1.0f);
  EXPECT_TRUE(asset.warnings.empty());
  // Not normalised: integer weights are not allowed.
  f.json["accessors"][a].erase("normalized");
  ExpectError(f.Text(), "meshes[0].primitives[0].attributes.WEIGHTS_0: expected VEC4 of float", "");
}

TEST(ImportValid, ByteStrideInterleaved) {
  TestFile f = Base();
  // Three positions interleaved with a padding float: stride 16.
  const std::vector<float> interleaved = {0, 0, 0, 9, 2, 0, 0, 9, 0, 2, 0, 9};
  const int a = f.AddAccessor(interleaved, kFloat, "VEC3", 3);
  f.json["bufferViews"][f.json["accessors"][a]["bufferView"].get<int>()]["byteStride"] = 16;
  f.json["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = a;
  Asset asset;
  std::string error;
  ASSERT_TRUE(Import(f.Text(), &asset, &error)) << error;
  EXPECT_EQ(asset.meshes[0].primitives[0].positions[1], glm::vec3(2, 0, 0));
  EXPECT_EQ(asset.meshes[0].primitives[0].positions[2], glm::vec3(0, 2, 0));
}

TEST(ImportValid, WarnsAndRenormalises) {
  Data d;
  d.rotations = {0, 0, 0, 2, 0, 0, 0.70710678f, 0.70710678f};  // key 0 has length 2
  d.weights = {0.25f, 0.25f, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0};    // vertex 0 sums to 0.5
  Asset asset;
  std::string error;
  ASSERT_TRUE(Import(Base(d).Text(), &asset, &error)) << error;
  std::string all;
  for (const std::string& w : asset.warnings) all += w + "\n";
  EXPECT_THAT(all, HasSubstr("animations[0].samplers[0].output: accessors[5]: 1 of 2 rotation "
                             "keys not unit length (|q| off by up to 1 at key 0; renormalised)"));
  EXPECT_THAT(all, HasSubstr("meshes[0].primitives[0].attributes: 1 vertices have weights not"));
  EXPECT_FLOAT_EQ(asset.skins[0].clips[0].values[3], 1.0f);
  EXPECT_FLOAT_EQ(asset.meshes[0].primitives[0].weights[0][0][0], 0.5f);
}

TEST(ImportErrors, MissingFile) {
  Asset asset;
  std::string error;
  EXPECT_FALSE(ImportFile("/nonexistent/dir/nope.gltf", &asset, &error));
  EXPECT_EQ(error.rfind("nope.gltf: ", 0), 0u) << error;
  EXPECT_THAT(error, HasSubstr("no such file"));
}

TEST(ImportErrors, TruncatedAndMalformedJson) {
  const std::string text = Base().Text();
  ExpectError(text.substr(0, text.size() / 2), "malformed JSON at byte", "");
  ExpectError("{\"asset\": {\"version\": \"2.0\"}, \"nodes\": [}", "malformed JSON at byte", "");
  ExpectError("[1, 2]", "JSON root is not an object", "");
  ExpectError("{\"asset\": {\"version\": \"1.0\"}}", "asset.version", "not glTF 2");
  ExpectError("{}", "asset: required but missing", "");
  ExpectError(std::string(1000, '['), "JSON nests deeper", "");
}

TEST(ImportErrors, TruncatedAndMalformedGlb) {
  const std::vector<uint8_t> glb = Base().Glb();
  auto expect = [](std::vector<uint8_t> bytes, const std::string& prefix) {
    Asset asset;
    std::string error;
    EXPECT_FALSE(ImportMemory(bytes, "t.glb", {}, &asset, &error));
    EXPECT_EQ(error.rfind("t.glb: " + prefix, 0), 0u) << error;
  };
  for (size_t cut :
       {size_t{4}, size_t{11}, size_t{12}, size_t{19}, glb.size() / 2, glb.size() - 1}) {
    SCOPED_TRACE(cut);
    expect(std::vector<uint8_t>(glb.begin(), glb.begin() + static_cast<long>(cut)), "GLB");
  }
  std::vector<uint8_t> bad = glb;
  bad[12] = 0xFF;  // JSON chunk length far past the end
  bad[13] = 0xFF;
  expect(bad, "GLB chunk 0: length");
  bad = glb;
  bad[4] = 1;  // version 1
  expect(bad, "GLB header: version 1");
  // BIN chunk header claiming 8 more bytes than present (tinygltf 2.7.0 would read past).
  bad = glb;
  uint32_t json_len = 0, bin_len = 0;
  std::memcpy(&json_len, &bad[12], 4);
  const size_t bin_header = 20 + json_len;
  std::memcpy(&bin_len, &bad[bin_header], 4);
  bin_len += 8;
  std::memcpy(&bad[bin_header], &bin_len, 4);
  expect(bad, "GLB chunk 1: length");
}

TEST(ImportErrors, OutOfRangeIndices) {
  TestFile f = Base();
  f.json["nodes"][0]["mesh"] = 7;
  ExpectError(f.Text(), "nodes[0].mesh: index 7 out of range", "1 meshes");
  f = Base();
  f.json["animations"][0]["channels"][0]["target"]["node"] = 3;
  ExpectError(f.Text(), "animations[0].channels[0].target.node: index 3 out of range", "nodes");
  f = Base();
  f.json["animations"][0]["samplers"][0]["output"] = 40;
  ExpectError(f.Text(), "animations[0].samplers[0].output: index 40 out of range", "accessors");
  f = Base();
  f.json["accessors"][2]["bufferView"] = -1;
  ExpectError(f.Text(), "meshes[0].primitives[0].attributes.WEIGHTS_0: accessors[2].bufferView",
              "out of range");
  f = Base();
  f.json["bufferViews"][0]["buffer"] = 1;
  ExpectError(f.Text(), "bufferViews[0].buffer: index 1 out of range", "buffers");
}

TEST(ImportErrors, BufferShorterThanItsViews) {
  TestFile f = Base();
  f.json["bufferViews"][5]["byteLength"] = 1000;
  ExpectError(f.Text(), "bufferViews[5]: byteOffset", "runs past buffers[0]");
}

TEST(ImportErrors, AccessorPastItsBufferView) {
  TestFile f = Base();
  f.json["accessors"][4]["count"] = 3;
  ExpectError(f.Text(), "animations[0].samplers[0].input: accessors[4]: byteOffset 0",
              "runs past bufferViews[4]");
  f = Base();
  f.json["accessors"][5]["byteOffset"] = 4;
  ExpectError(f.Text(), "animations[0].samplers[0].output: accessors[5]",
              "runs past bufferViews[5]");
}

TEST(ImportErrors, NodeCycles) {
  TestFile f = Base();
  f.json["nodes"][2]["children"] = {1};
  ExpectError(f.Text(), "nodes[1]: node hierarchy has a cycle", "");
  f = Base();
  f.json["nodes"][2]["children"] = {2};
  ExpectError(f.Text(), "nodes[2].children[0]: node 2 is its own child", "");
  f = Base();
  f.json["nodes"][0]["children"] = {2};  // a second parent
  ExpectError(f.Text(), "nodes[1].children: node 2 already has parent 0", "");
}

TEST(ImportErrors, NanAndInfKeys) {
  Data d;
  d.times[1] = std::numeric_limits<float>::quiet_NaN();
  ExpectError(Base(d).Text(), "animations[0].samplers[0].input: accessors[4]", "is NaN");
  d = Data();
  d.rotations[5] = std::numeric_limits<float>::infinity();
  ExpectError(Base(d).Text(), "animations[0].samplers[0].output: accessors[5]", "infinite");
}

TEST(ImportErrors, NonIncreasingKeyTimes) {
  Data d;
  d.times = {0.5f, 0.5f};
  ExpectError(Base(d).Text(), "animations[0].samplers[0].input: key times not strictly increasing",
              "");
  d.times = {1.0f, 0.5f};
  ExpectError(Base(d).Text(), "animations[0].samplers[0].input: key times not strictly increasing",
              "");
}

TEST(ImportErrors, UnknownInterpolationAndPath) {
  TestFile f = Base();
  f.json["animations"][0]["samplers"][0]["interpolation"] = "HERMITE";
  ExpectError(f.Text(), "animations[0].samplers[0].interpolation: unknown interpolation 'HERMITE'",
              "");
  f = Base();
  f.json["animations"][0]["channels"][0]["target"]["path"] = "pointer";
  ExpectError(f.Text(), "animations[0].channels[0].target.path: unknown path", "");
}

TEST(ImportErrors, KeyCountMismatch) {
  TestFile f = Base();
  f.json["accessors"][5]["count"] = 1;
  ExpectError(f.Text(), "animations[0].samplers[0]: input has 2 keys, output has 1", "");
  f = Base();
  f.json["animations"][0]["samplers"][0]["interpolation"] = "CUBICSPLINE";
  ExpectError(f.Text(), "animations[0].samplers[0]: input has 2 keys, output has 2", "expected 6");
}

TEST(ImportErrors, TooFewInverseBindMatrices) {
  TestFile f = Base();
  f.json["accessors"][3]["count"] = 1;
  ExpectError(f.Text(), "skins[0].inverseBindMatrices: 1 matrices for 2 joints", "");
}

TEST(ImportErrors, JointIndexBeyondTheSkin) {
  Data d;
  d.joints[4] = 2;  // vertex 1, first influence: joint 2 of a 2-joint skin
  ExpectError(Base(d).Text(), "meshes[0].primitives[0].attributes.JOINTS_0: vertex 1 uses joint 2",
              "skins[0] has 2 joints");
}

TEST(ImportErrors, SkinJointsThatAreNotNodes) {
  TestFile f = Base();
  f.json["skins"][0]["joints"] = {1, 9};
  ExpectError(f.Text(), "skins[0].joints[1]: 9 is not a node", "");
  f.json["skins"][0]["joints"] = {1, "two"};
  ExpectError(f.Text(), "skins[0].joints[1]", "is not a node");
  f.json["skins"][0]["joints"] = {1, 1};
  ExpectError(f.Text(), "skins[0].joints[1]: node 1 is listed twice", "");
}

TEST(ImportErrors, ExternalBufferFromMemoryIsRefused) {
  TestFile f = Base();
  Json j = f.json;
  j["buffers"] = Json::array({{{"byteLength", f.bin.size()}, {"uri", "data.bin"}}});
  ExpectError(j.dump(), "buffers[0].uri: external file 'data.bin'", "from memory");
  j["buffers"][0]["uri"] = "data:application/octet-stream;base64,AAAA";
  ExpectError(j.dump(), "buffers[0]: data URI holds 3 bytes", "byteLength is");
}

TEST(ImportErrors, NodeTransformsOutOfFloatRange) {
  TestFile f = Base();
  f.json["nodes"][2]["translation"] = {1e39, 0, 0};
  ExpectError(f.Text(), "nodes[2].translation[0]: not a finite number in float range", "");
  f = Base();
  f.json["nodes"][2]["rotation"] = {0, 0};
  ExpectError(f.Text(), "nodes[2].rotation: expected an array of 4 numbers", "");
  f.json["nodes"][2]["rotation"] = {0, 0, 0, 0};
  ExpectError(f.Text(), "nodes[2].rotation: zero-length quaternion", "");
}

TEST(ImportErrors, NodeWeightsWithoutMorphTargets) {
  TestFile f = Base();
  f.json["nodes"][0]["weights"] = {0.5};
  ExpectError(f.Text(), "nodes[0].weights: 1 weights, its mesh has 0 morph targets", "");
}

TEST(ImportErrors, WeightsChannelWithoutMorphTargets) {
  TestFile f = Base();
  f.json["animations"][0]["channels"][0]["target"]["path"] = "weights";
  ExpectError(f.Text(), "animations[0].channels[0]: weights target nodes[2]", "no mesh with morph");
}

}  // namespace
}  // namespace posecast::anim::import
