// Internal to anim/import: the raw glTF document (JSON + decoded buffers) and the checked
// readers every later stage uses. Errors are "glTF path: message"; the caller adds the file name.
#pragma once

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <vector>

namespace posecast::anim::import::detail {

using Json = nlohmann::json;

struct Document {
  Json root;
  std::vector<std::vector<uint8_t>> buffers;  // buffers[i].size() == buffers[i].byteLength
  std::vector<std::string> warnings;
};

// Parses .glb or .gltf bytes (decided by the "glTF" magic), validates the GLB container, the
// JSON syntax and every buffer / bufferView / image range, then lets tinygltf decode the buffers
// (data URIs, the GLB BIN chunk, external files under base_dir when allow_external).
bool LoadDocument(std::span<const uint8_t> bytes, const std::filesystem::path& base_dir,
                  bool allow_external, Document* doc, std::string* error);

// "#<index>", the name of an unnamed node, mesh or animation.
std::string IndexName(size_t index);

// "name[i]" path helpers.
std::string Path(const std::string& base, const char* member);
std::string Path(const std::string& base, size_t index);

// Checked JSON readers. Each returns false and sets *error ("path.key: problem") when the member
// is present but malformed, or absent and required. Absent optional members leave *out as is.
const Json* Member(const Json& object, const char* key);
bool ReadArray(const Json& object, const char* key, const std::string& path, bool required,
               const Json** out, std::string* error);
bool ReadObject(const Json& object, const char* key, const std::string& path, bool required,
                const Json** out, std::string* error);
bool ReadUint(const Json& object, const char* key, const std::string& path, bool required,
              uint64_t max, uint64_t* out, std::string* error);
// An index into an array of `count` elements named `what` (e.g. "accessors").
bool ReadIndex(const Json& object, const char* key, const std::string& path, bool required,
               size_t count, const char* what, int* out, std::string* error);
bool ReadString(const Json& object, const char* key, const std::string& path, bool required,
                std::string* out, std::string* error);
bool ReadBool(const Json& object, const char* key, const std::string& path, bool* out,
              std::string* error);
// Finite numbers; exactly `size` of them unless size == 0 (any count).
bool ReadNumbers(const Json& object, const char* key, const std::string& path, size_t size,
                 std::vector<double>* out, std::string* error);
// Size of a top-level array (0 when absent); false when present but not an array.
bool TopLevelCount(const Json& root, const char* key, size_t* count, std::string* error);
// The element `index` of top-level array `key` (caller checked the index).
const Json& Element(const Json& root, const char* key, size_t index);

}  // namespace posecast::anim::import::detail
