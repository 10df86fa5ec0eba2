#include "server/commands/load_asset.h"

#include <cstdio>

#if __has_include("anim/default_rig/default_character.h")
#include "anim/default_rig/default_character.h"
#define POSECAST_HAS_DEFAULT_RIG 1
#endif

namespace posecast::cli {

bool LoadAsset(std::string_view file_or_default, anim::import::Asset* asset, std::string* error) {
  if (file_or_default == "default") {
#ifdef POSECAST_HAS_DEFAULT_RIG
    // The embedded character goes through the same importer as any file, so it is validated
    // by the same rules.
    return anim::import::ImportMemory(default_rig::DefaultCharacterGlb(), "default", {}, asset,
                                      error);
#else
    *error = "default: this build has no embedded default character";
    return false;
#endif
  }
  return anim::import::ImportFile(std::filesystem::path(file_or_default), asset, error);
}

}  // namespace posecast::cli

namespace posecast::cli {

void PrintImportWarnings(std::string_view label, const anim::import::Asset& asset) {
  for (const std::string& w : asset.warnings) {
    std::fprintf(stderr, "%.*s: warning: %s: %s\n", static_cast<int>(label.size()), label.data(),
                 asset.name.c_str(), w.c_str());
  }
}

}  // namespace posecast::cli
