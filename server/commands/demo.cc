// `posecast demo [--out FILE.glb]`: the main job until the daemon exists. Loads the embedded
// default character through the importer (as `default`), prints an evaluation summary made
// with the runtime jobs (joints, clips, joint positions over one walk cycle) and writes the
// character as a .glb (default: default.glb in the current directory).
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "anim/default_rig/default_character.h"
#include "anim/local_to_model_job.h"
#include "anim/sampling_job.h"
#include "protocol/crypto.h"
#include "server/commands/commands.h"
#include "server/commands/load_asset.h"

namespace posecast::cli {
namespace {

// Walk and run speeds live in the animations' glTF extras, which the runtime clip does not
// carry; read them from the GLB's JSON chunk.
double ClipSpeed(const std::string& clip_name) {
  const std::vector<uint8_t>& glb = default_rig::DefaultCharacterGlb();
  const uint32_t json_length = uint32_t{glb[12]} | uint32_t{glb[13]} << 8 |
                               uint32_t{glb[14]} << 16 | uint32_t{glb[15]} << 24;
  const char* text = reinterpret_cast<const char*>(glb.data() + 20);
  const nlohmann::json gltf = nlohmann::json::parse(text, text + json_length, nullptr, false);
  if (gltf.is_discarded()) return 0.0;
  for (const nlohmann::json& a : gltf.value("animations", nlohmann::json::array())) {
    if (a.value("name", "") == clip_name && a.contains("extras")) {
      return a["extras"].value("speed_mps", 0.0);
    }
  }
  return 0.0;
}

int FindSlot(const anim::Skeleton& s, const std::string& name) {
  for (int i = 0; i < s.num_slots(); ++i) {
    if (s.names[static_cast<size_t>(i)] == name) return i;
  }
  return -1;
}

int Demo(const std::string& out) {
  anim::import::Asset asset;
  std::string error;
  if (!LoadAsset("default", &asset, &error)) {
    std::fprintf(stderr, "posecast demo: %s\n", error.c_str());
    return 1;
  }
  if (asset.skins.empty() || asset.meshes.empty()) {
    std::fprintf(stderr, "posecast demo: default: no skin or mesh\n");
    return 1;
  }
  const anim::import::Rig& rig = asset.skins[0];
  const anim::Skeleton& s = rig.skeleton;
  const anim::import::Primitive& primitive =
      asset.meshes[static_cast<size_t>(rig.mesh)].primitives.at(0);

  std::printf("posecast demo: the embedded default character (%zu bytes, sha256 %s)\n",
              default_rig::DefaultCharacterGlb().size(),
              protocol::HexString(protocol::Sha256(default_rig::DefaultCharacterGlb())).c_str());
  std::printf("\nskeleton: %d joints (metres, Y up, facing +Z)\n ", s.num_joints());
  for (int16_t slot : s.joint_slots) std::printf(" %s", s.names[static_cast<size_t>(slot)].c_str());
  std::printf("\nmesh: %zu vertices, %zu triangles, %zu morph target(s), %zu influence set(s)\n",
              primitive.positions.size(), primitive.indices.size() / 3,
              primitive.target_positions.size(), primitive.joints.size());
  std::printf("\nclips:\n");
  for (const anim::Clip& clip : rig.clips) {
    const double speed = ClipSpeed(clip.name);
    std::printf("  %-5s %6.3f s  %3d tracks", clip.name.c_str(), clip.duration(),
                clip.num_tracks());
    if (speed > 0.0)
      std::printf("  %.2f m/s root motion (the root joint moves +Z at this speed)", speed);
    std::printf("\n");
  }

  // One walk cycle through SamplingJob and LocalToModelJob, in model space.
  int walk = -1;
  for (size_t i = 0; i < rig.clips.size(); ++i) {
    if (rig.clips[i].name == "walk") walk = static_cast<int>(i);
  }
  if (walk >= 0) {
    const anim::Clip& clip = rig.clips[static_cast<size_t>(walk)];
    const double speed = ClipSpeed("walk");
    const char* joints[] = {"foot_l", "foot_r", "hand_l", "hand_r", "head"};
    std::printf(
        "\nwalk cycle, joint positions x y z in model space (the root moves +Z at %.2f m/s):\n",
        speed);
    std::printf("  %6s", "t");
    for (const char* j : joints) std::printf("  %-23s", j);
    std::printf("\n");
    std::vector<anim::Transform> locals(static_cast<size_t>(s.num_slots()));
    std::vector<glm::mat4> models(locals.size());
    std::vector<float> morph(static_cast<size_t>(s.num_morph_weights()));
    anim::SamplingContext context;
    context.Resize(clip.num_tracks());
    constexpr int kSteps = 8;
    for (int k = 0; k <= kSteps; ++k) {
      const float t = clip.start_time + clip.duration() * static_cast<float>(k) / kSteps;
      anim::SamplingJob sampling;
      sampling.skeleton = &s;
      sampling.clip = &clip;
      sampling.time = t;
      sampling.context = &context;
      sampling.output = locals;
      sampling.morph_weights = morph;
      anim::LocalToModelJob fk;
      fk.skeleton = &s;
      fk.input = locals;
      fk.output = models;
      if (!sampling.Run() || !fk.Run()) {
        std::fprintf(stderr, "posecast demo: evaluating walk at t=%g failed\n", t);
        return 1;
      }
      std::printf("  %6.3f", t);
      for (const char* j : joints) {
        const int slot = FindSlot(s, j);
        if (slot < 0) {
          std::printf("  %-23s", "-");
          continue;
        }
        const glm::vec4 p = models[static_cast<size_t>(slot)][3];
        std::printf("  %7.3f %7.3f %7.3f", p.x, p.y, p.z);
      }
      std::printf("\n");
    }
  }

  if (!WriteDefaultCharacter(out)) return 1;
  std::printf("\nwrote %s\n", out.c_str());
  return 0;
}

}  // namespace

void AddDemo(CommandLine& cl, CLI::App& parent) {
  auto out = std::make_shared<std::string>("default.glb");
  CLI::App& cmd = cl.Add(parent, "demo", "a tour of the embedded default character",
                         Usage{"posecast demo", "usage: posecast demo [--out FILE.glb]"},
                         [out] { return Demo(*out); });
  cmd.add_option("--out", *out, "where the character's .glb goes (default: default.glb)")
      ->type_name("FILE.glb")
      ->check([](const std::string& v) {
        return v.empty() ? std::string("expected a file name") : std::string();
      });
}

}  // namespace posecast::cli
