// Shared by the commands that take "a FILE or the word default": loads a glTF asset from a
// file, or the embedded default character when the argument is exactly `default`.
#pragma once

#include <string>
#include <string_view>

#include "anim/import/gltf_import.h"

namespace posecast::cli {

// On failure returns false and sets *error to one line naming the file and the glTF path.
bool LoadAsset(std::string_view file_or_default, anim::import::Asset* asset, std::string* error);

// The importer's warnings on stderr, one line each: "LABEL: warning: FILE: WARNING" (e.g. a
// rotation accessor whose keys are not unit length). Warnings never change the exit status.
void PrintImportWarnings(std::string_view label, const anim::import::Asset& asset);

}  // namespace posecast::cli
