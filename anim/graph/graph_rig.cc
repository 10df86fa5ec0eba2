#include "anim/graph/graph_rig.h"

#include <fstream>
#include <sstream>

#include "anim/default_rig/default_character.h"
#include "anim/import/gltf_import.h"

namespace posecast::graph {

std::shared_ptr<const Rig> LoadRig(std::string_view name, const std::filesystem::path& base_dir,
                                   std::string* error) {
  anim::import::Asset asset;
  if (name == "default") {
    const std::vector<uint8_t>& glb = default_rig::DefaultCharacterGlb();
    if (!anim::import::ImportMemory(glb, "default", {}, &asset, error)) return nullptr;
  } else {
    std::filesystem::path path(name);
    if (path.is_relative()) path = base_dir / path;
    if (!anim::import::ImportFile(path, &asset, error)) return nullptr;
  }
  auto rig = std::make_shared<Rig>();
  anim::import::Rig& source = asset.skins.empty() ? asset.nodes : asset.skins.front();
  rig->skeleton = std::move(source.skeleton);
  rig->clips = std::move(source.clips);
  return rig;
}

LoadResult LoadGraphWithRig(std::string_view text, std::string_view label,
                            const std::filesystem::path& base_dir, std::string_view rig_override) {
  LoadResult result;
  std::string rig_name;
  if (!ReadRigName(text, label, &rig_name, &result.problems)) return result;
  if (!rig_override.empty()) rig_name = std::string(rig_override);
  std::string error;
  std::shared_ptr<const Rig> rig = LoadRig(rig_name, base_dir, &error);
  if (rig == nullptr) {
    result.problems.push_back(std::string(label) + ": rig: cannot load '" + rig_name +
                              "': " + error);
    return result;
  }
  return LoadGraph(text, label, std::move(rig));
}

LoadResult LoadGraphFile(const std::filesystem::path& path, std::string_view rig_override) {
  const std::string label = path.filename().string();
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    LoadResult result;
    result.problems.push_back(label + ": cannot read " + path.string());
    return result;
  }
  std::stringstream buffer;
  buffer << in.rdbuf();
  return LoadGraphWithRig(buffer.str(), label, path.parent_path(), rig_override);
}

}  // namespace posecast::graph
