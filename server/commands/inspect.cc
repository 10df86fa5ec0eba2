// `posecast inspect FILE|default`: skins, joints, clips (durations, channels, interpolations)
// and meshes as human-readable text on stdout. Warnings from the importer are listed last, and
// also go to stderr (one line each) like every command that imports.
#include <cstdio>
#include <memory>
#include <string>

#include "server/commands/commands.h"
#include "server/commands/load_asset.h"

namespace posecast::cli {
namespace {

const char* PathName(anim::TrackPath p) {
  switch (p) {
    case anim::TrackPath::kTranslation:
      return "translation";
    case anim::TrackPath::kRotation:
      return "rotation";
    case anim::TrackPath::kScale:
      return "scale";
    case anim::TrackPath::kWeights:
      return "weights";
  }
  return "?";
}

const char* InterpolationName(anim::Interpolation i) {
  switch (i) {
    case anim::Interpolation::kStep:
      return "STEP";
    case anim::Interpolation::kLinear:
      return "LINEAR";
    case anim::Interpolation::kCubicSpline:
      return "CUBICSPLINE";
  }
  return "?";
}

void PrintRig(const anim::import::Rig& rig) {
  const anim::Skeleton& s = rig.skeleton;
  std::printf("skin %d: %d joints, %d slots, mesh node %d, mesh %d\n", rig.skin, s.num_joints(),
              s.num_slots(), rig.mesh_node, rig.mesh);
  std::printf("  joints in skin order (palette index: name, node, parent):\n");
  for (int j = 0; j < s.num_joints(); ++j) {
    const int slot = s.joint_slots[static_cast<size_t>(j)];
    const int parent = s.parents[static_cast<size_t>(slot)];
    std::printf("    %3d: %s  node %d  parent %s\n", j, s.names[static_cast<size_t>(slot)].c_str(),
                s.source_nodes[static_cast<size_t>(slot)],
                parent < 0 ? "-" : s.names[static_cast<size_t>(parent)].c_str());
  }
  for (int slot = 0; slot < s.num_slots(); ++slot) {
    bool is_joint = false;
    for (int16_t js : s.joint_slots) is_joint = is_joint || js == slot;
    if (!is_joint) {
      std::printf("    non-joint slot: %s  node %d%s\n", s.names[static_cast<size_t>(slot)].c_str(),
                  s.source_nodes[static_cast<size_t>(slot)],
                  slot == s.mesh_slot ? "  (skinned mesh node)" : "");
    }
  }
}

int Inspect(const std::string& file) {
  anim::import::Asset asset;
  std::string error;
  if (!LoadAsset(file, &asset, &error)) {
    std::fprintf(stderr, "posecast inspect: %s\n", error.c_str());
    return 1;
  }
  PrintImportWarnings("posecast inspect", asset);
  const anim::import::Rig& nodes = asset.nodes;
  std::printf("%s: %d nodes, %zu skins, %zu animations, %zu meshes\n", asset.name.c_str(),
              asset.num_nodes, asset.skins.size(), nodes.clips.size(), asset.meshes.size());
  for (const anim::import::Rig& rig : asset.skins) PrintRig(rig);
  std::printf("animations:\n");
  for (size_t a = 0; a < nodes.clips.size(); ++a) {
    const anim::Clip& clip = nodes.clips[a];
    // Duration is the last key time (the timeline starts at 0), as glTF tools report it.
    std::printf("  %zu: %s  %.3f s (keys %.6g .. %.6g), %d channels\n", a, clip.name.c_str(),
                static_cast<double>(clip.end_time), static_cast<double>(clip.start_time),
                static_cast<double>(clip.end_time), clip.num_tracks());
    for (const anim::Track& t : clip.tracks) {
      std::printf("      %s (node %d) %s %s, %u keys [%.6g, %.6g]\n",
                  nodes.skeleton.names[static_cast<size_t>(t.slot)].c_str(),
                  nodes.skeleton.source_nodes[static_cast<size_t>(t.slot)], PathName(t.path),
                  InterpolationName(t.interpolation), t.num_keys,
                  static_cast<double>(clip.times[t.first_key]),
                  static_cast<double>(clip.times[t.first_key + t.num_keys - 1]));
    }
  }
  std::printf("meshes:\n");
  for (size_t m = 0; m < asset.meshes.size(); ++m) {
    const anim::import::Mesh& mesh = asset.meshes[m];
    std::printf("  %zu: %s  %zu primitives, %d morph targets\n", m, mesh.name.c_str(),
                mesh.primitives.size(), mesh.num_targets());
    for (size_t p = 0; p < mesh.primitives.size(); ++p) {
      const anim::import::Primitive& prim = mesh.primitives[p];
      std::printf("      primitive %zu: %zu vertices, %zu indices, normals %s, %zu joint sets", p,
                  prim.positions.size(), prim.indices.size(), prim.normals.empty() ? "no" : "yes",
                  prim.joints.size());
      if (!prim.positions.empty()) {
        std::printf(", bbox [%.6g %.6g %.6g] .. [%.6g %.6g %.6g]", prim.min.x, prim.min.y,
                    prim.min.z, prim.max.x, prim.max.y, prim.max.z);
      }
      std::printf("\n");
    }
  }
  if (!asset.warnings.empty()) {
    std::printf("warnings:\n");
    for (const std::string& w : asset.warnings) std::printf("  %s\n", w.c_str());
  }
  return 0;
}

}  // namespace

void AddInspect(CommandLine& cl, CLI::App& parent) {
  auto file = std::make_shared<std::string>();
  CLI::App& cmd =
      cl.Add(parent, "inspect", "skins, joints, clips and meshes of a glTF file, as text",
             Usage{"posecast inspect", "usage: posecast inspect FILE|default", 1},
             [file] { return Inspect(*file); });
  cmd.add_option("FILE", *file, "a .gltf or .glb file, or `default` (the embedded character)")
      ->required()
      ->type_name("");
}

}  // namespace posecast::cli
