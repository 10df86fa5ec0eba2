// `posecast eval FILE|default --clip NAME|INDEX --times T1,T2,... [--skin N] [--vertices]`
// Evaluates a clip at the given times through the runtime jobs and prints ONE JSON object on
// stdout (checked by tools outside the project; keep the shape). Errors: exit 1, stderr only.
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "anim/local_to_model_job.h"
#include "anim/palette_job.h"
#include "anim/sampling_job.h"
#include "client/cli/values.h"
#include "server/commands/commands.h"
#include "server/commands/load_asset.h"

namespace posecast::cli {
namespace {

using Json = nlohmann::json;
using anim::import::Asset;
using anim::import::Rig;

struct EvalOptions {
  std::string file;
  std::string clip;
  std::vector<double> times;
  std::optional<int> skin;
  bool vertices = false;
};

int Fail(const std::string& message) {
  std::fprintf(stderr, "posecast eval: %s\n", message.c_str());
  return 1;
}

bool ParseTimes(std::string_view text, std::vector<double>* out, std::string* error) {
  size_t start = 0;
  while (true) {
    const size_t comma = text.find(',', start);
    const std::string item(
        text.substr(start, comma == std::string_view::npos ? comma : comma - start));
    char* end = nullptr;
    errno = 0;
    const double t = std::strtod(item.c_str(), &end);
    if (item.empty() || end != item.c_str() + item.size() || errno != 0 || !std::isfinite(t)) {
      *error = "--times: '" + item + "' is not a finite number of seconds";
      return false;
    }
    out->push_back(t);
    if (comma == std::string_view::npos) return true;
    start = comma + 1;
  }
}

bool ParseIndex(std::string_view text, int* out) {
  if (text.empty() || text.size() > 9) return false;
  int v = 0;
  for (char c : text) {
    if (c < '0' || c > '9') return false;
    v = v * 10 + (c - '0');
  }
  *out = v;
  return true;
}

// Name first, then index.
int FindClip(const Rig& rig, const std::string& spec) {
  for (size_t i = 0; i < rig.clips.size(); ++i) {
    if (rig.clips[i].name == spec) return static_cast<int>(i);
  }
  int index = -1;
  if (ParseIndex(spec, &index) && index < static_cast<int>(rig.clips.size())) return index;
  return -1;
}

Json Matrix(const glm::mat4& m) {
  Json out = Json::array();
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 4; ++r) out.push_back(static_cast<double>(m[c][r]));
  }
  return out;
}

struct Pose {
  std::vector<anim::Transform> locals;
  std::vector<glm::mat4> models;
  std::vector<float> morph_weights;
};

bool SamplePose(const Rig& rig, const anim::Clip& clip, float t, anim::SamplingContext* context,
                Pose* pose) {
  const anim::Skeleton& s = rig.skeleton;
  pose->locals.resize(static_cast<size_t>(s.num_slots()));
  pose->models.resize(static_cast<size_t>(s.num_slots()));
  pose->morph_weights.resize(static_cast<size_t>(s.num_morph_weights()));
  anim::SamplingJob sampling;
  sampling.skeleton = &s;
  sampling.clip = &clip;
  sampling.time = t;  // not wrapped: every track clamps to its own keys
  sampling.context = context;
  sampling.output = pose->locals;
  sampling.morph_weights = pose->morph_weights;
  anim::LocalToModelJob fk;
  fk.skeleton = &s;
  fk.input = pose->locals;
  fk.output = pose->models;
  return sampling.Run() && fk.Run();
}

int EvalSkin(const Asset& asset, const EvalOptions& o) {
  const int skin = o.skin.value_or(0);
  if (skin < 0 || skin >= static_cast<int>(asset.skins.size())) {
    return Fail(asset.name + ": --skin " + std::to_string(skin) + " out of range (" +
                std::to_string(asset.skins.size()) + " skins)");
  }
  const Rig& rig = asset.skins[static_cast<size_t>(skin)];
  const anim::Skeleton& s = rig.skeleton;
  const int clip_index = FindClip(rig, o.clip);
  if (clip_index < 0) {
    return Fail(asset.name + ": no clip named or numbered '" + o.clip + "' (" +
                std::to_string(rig.clips.size()) + " animations)");
  }
  const anim::Clip& clip = rig.clips[static_cast<size_t>(clip_index)];
  const anim::import::Primitive* primitive = nullptr;
  if (o.vertices) {
    if (rig.mesh < 0) return Fail(asset.name + ": skins[" + std::to_string(skin) + "] has no mesh");
    primitive = &asset.meshes[static_cast<size_t>(rig.mesh)].primitives[0];
    if (primitive->positions.empty()) {
      return Fail(asset.name + ": meshes[" + std::to_string(rig.mesh) +
                  "].primitives[0] has no POSITION");
    }
  }

  Json out;
  out["file"] = asset.name;
  out["clip"] = clip.name;
  out["clip_index"] = clip_index;
  out["skin"] = skin;
  out["mesh_node"] = rig.mesh_node;
  Json& joints = out["joints"] = Json::array();
  for (int16_t slot : s.joint_slots) joints.push_back(s.names[static_cast<size_t>(slot)]);
  Json& frames = out["frames"] = Json::array();

  anim::SamplingContext context;
  context.Resize(clip.num_tracks());
  Pose pose;
  std::vector<glm::mat4> palette(static_cast<size_t>(s.num_joints()));
  std::vector<glm::mat4> skinning(palette.size());
  for (double t : o.times) {
    anim::PaletteJob palette_job;
    palette_job.skeleton = &s;
    palette_job.palette = palette;
    if (!SamplePose(rig, clip, static_cast<float>(t), &context, &pose)) {
      return Fail(asset.name + ": sampling failed at t=" + std::to_string(t));
    }
    palette_job.models = pose.models;
    if (!palette_job.Run()) {
      return Fail(asset.name + ": palette failed at t=" + std::to_string(t) +
                  " (singular mesh node matrix?)");
    }
    Json frame;
    frame["t"] = t;
    Json& world = frame["joint_world"] = Json::array();
    Json& pal = frame["palette"] = Json::array();
    for (size_t j = 0; j < palette.size(); ++j) {
      const glm::mat4& w = pose.models[static_cast<size_t>(s.joint_slots[j])];
      world.push_back(Matrix(w));
      pal.push_back(Matrix(palette[j]));
      skinning[j] = w * s.inverse_binds[j];
    }
    if (primitive != nullptr) {
      Json& positions = frame["skinned_positions"] = Json::array();
      for (size_t v = 0; v < primitive->positions.size(); ++v) {
        glm::vec3 p = primitive->positions[v];
        for (size_t k = 0; k < primitive->target_positions.size(); ++k) {
          if (!primitive->target_positions[k].empty() && k < pose.morph_weights.size()) {
            p += pose.morph_weights[k] * primitive->target_positions[k][v];
          }
        }
        glm::dvec3 sum(0.0);
        for (size_t set = 0; set < primitive->joints.size(); ++set) {
          for (int i = 0; i < 4; ++i) {
            const float w = primitive->weights[set][v][i];
            if (w == 0.0f) continue;
            const glm::vec4 q = skinning[primitive->joints[set][v][i]] * glm::vec4(p, 1.0f);
            sum += static_cast<double>(w) * glm::dvec3(q);
          }
        }
        positions.push_back(Json::array({sum.x, sum.y, sum.z}));
      }
    }
    if (!pose.morph_weights.empty()) {
      Json& weights = frame["morph_weights"] = Json::array();
      for (float w : pose.morph_weights) weights.push_back(static_cast<double>(w));
    }
    frames.push_back(std::move(frame));
  }
  std::printf("%s\n", out.dump(-1, ' ', false, Json::error_handler_t::replace).c_str());
  return 0;
}

// Files without skins: every node the clip moves, plus morph weights it animates.
int EvalNodes(const Asset& asset, const EvalOptions& o) {
  const Rig& rig = asset.nodes;
  const anim::Skeleton& s = rig.skeleton;
  if (s.num_slots() == 0) return Fail(asset.name + ": no nodes to evaluate");
  const int clip_index = FindClip(rig, o.clip);
  if (clip_index < 0) {
    return Fail(asset.name + ": no clip named or numbered '" + o.clip + "' (" +
                std::to_string(rig.clips.size()) + " animations)");
  }
  const anim::Clip& clip = rig.clips[static_cast<size_t>(clip_index)];
  std::vector<int> moved_slots, weight_tracks;
  for (int i = 0; i < clip.num_tracks(); ++i) {
    const anim::Track& track = clip.tracks[static_cast<size_t>(i)];
    if (track.path == anim::TrackPath::kWeights) {
      weight_tracks.push_back(i);
    } else if (std::find(moved_slots.begin(), moved_slots.end(), track.slot) == moved_slots.end()) {
      moved_slots.push_back(track.slot);
    }
  }
  auto by_node = [&](int a, int b) {
    return s.source_nodes[static_cast<size_t>(a)] < s.source_nodes[static_cast<size_t>(b)];
  };
  std::sort(moved_slots.begin(), moved_slots.end(), by_node);
  std::sort(weight_tracks.begin(), weight_tracks.end(), [&](int a, int b) {
    return by_node(clip.tracks[static_cast<size_t>(a)].slot,
                   clip.tracks[static_cast<size_t>(b)].slot);
  });

  Json out;
  out["file"] = asset.name;
  out["clip"] = clip.name;
  out["clip_index"] = clip_index;
  Json& names = out["nodes"] = Json::array();
  for (int slot : moved_slots) names.push_back(s.names[static_cast<size_t>(slot)]);
  Json& weight_names = out["weights_nodes"] = Json::array();
  for (int i : weight_tracks) {
    weight_names.push_back(s.names[static_cast<size_t>(clip.tracks[static_cast<size_t>(i)].slot)]);
  }
  Json& frames = out["frames"] = Json::array();
  anim::SamplingContext context;
  context.Resize(clip.num_tracks());
  Pose pose;
  std::vector<float> weights;
  for (double t : o.times) {
    if (!SamplePose(rig, clip, static_cast<float>(t), &context, &pose)) {
      return Fail(asset.name + ": sampling failed at t=" + std::to_string(t));
    }
    Json frame;
    frame["t"] = t;
    Json& world = frame["nodes_world"] = Json::array();
    for (int slot : moved_slots) world.push_back(Matrix(pose.models[static_cast<size_t>(slot)]));
    Json& wout = frame["weights"] = Json::array();
    for (int i : weight_tracks) {
      const anim::Track& track = clip.tracks[static_cast<size_t>(i)];
      weights.resize(track.width);
      anim::SampleTrack(clip, track, static_cast<float>(t), context.cursors[static_cast<size_t>(i)],
                        weights.data());
      Json node_weights = Json::array();
      for (float w : weights) node_weights.push_back(static_cast<double>(w));
      wout.push_back(std::move(node_weights));
    }
    frames.push_back(std::move(frame));
  }
  std::printf("%s\n", out.dump(-1, ' ', false, Json::error_handler_t::replace).c_str());
  return 0;
}

int Eval(const EvalOptions& o) {
  Asset asset;
  std::string error;
  if (!LoadAsset(o.file, &asset, &error)) return Fail(error);
  PrintImportWarnings("posecast eval", asset);
  if (asset.skins.empty()) {
    if (o.skin.has_value()) return Fail(asset.name + ": --skin given but the file has no skins");
    if (o.vertices)
      return Fail(asset.name + ": --vertices needs a skinned mesh; the file has no skins");
    return EvalNodes(asset, o);
  }
  return EvalSkin(asset, o);
}

}  // namespace

void AddEval(CommandLine& cl, CLI::App& parent) {
  auto o = std::make_shared<EvalOptions>();
  CLI::App& cmd = cl.Add(
      parent, "eval", "evaluates a clip at given times and prints one JSON object",
      Usage{"posecast eval",
            "usage: posecast eval FILE|default --clip NAME|INDEX --times T1,T2,... [--skin N] "
            "[--vertices]",
            1},
      [o] { return Eval(*o); });
  cmd.add_option("FILE", o->file, "a .gltf or .glb file, or `default` (the embedded character)")
      ->required()
      ->type_name("");
  cmd.add_option("--clip", o->clip, "animation by name, else by index (a name wins)")
      ->required()
      ->type_name("NAME|INDEX");
  // Repeated --times add up; each value is one comma-separated list (negative times included).
  cmd.add_option_function<std::vector<std::string>>(
         "--times",
         [o](const std::vector<std::string>& lists) {
           for (const std::string& list : lists) {
             std::string error;
             if (!ParseTimes(list, &o->times, &error)) throw CLI::ValidationError(error);
           }
         },
         "seconds on the file's timeline (clamped to each track's keys)")
      ->required()
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll)
      ->type_name("T1,T2,...");
  AddValue<std::optional<int>>(
      cmd, "--skin", &o->skin,
      [](const std::string& text, std::optional<int>* out) {
        int skin = 0;
        if (!ParseIndex(text, &skin)) return false;
        *out = skin;
        return true;
      },
      "a skin index", "which skin (default 0)")
      ->type_name("N");
  cmd.add_flag("--vertices", o->vertices, "also print the skinned vertex positions");
}

}  // namespace posecast::cli
