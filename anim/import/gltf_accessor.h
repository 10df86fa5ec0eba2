// Internal to anim/import: checked accessor decoding (every component type, normalised
// integers, byteStride, matrix column padding, sparse substitution).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "anim/import/gltf_document.h"

namespace posecast::anim::import::detail {

enum ComponentType : int {
  kByte = 5120,
  kUnsignedByte = 5121,
  kShort = 5122,
  kUnsignedShort = 5123,
  kUnsignedInt = 5125,
  kFloat = 5126,
};

struct Accessor {
  int component_type = kFloat;
  int components = 1;  // SCALAR 1, VEC2..4, MAT2 4, MAT3 9, MAT4 16
  uint64_t count = 0;
  bool normalized = false;
  std::vector<double> values;  // count * components, normalised integers already scaled
};

// Decodes accessors[index], checking the accessor -> bufferView -> buffer chain, sparse indices
// (strictly increasing, below count) and that every value is finite. `context` is the glTF path
// of the reference (e.g. "animations[0].samplers[1].input") and prefixes every error.
bool ReadAccessor(const Document& doc, int index, const std::string& context, Accessor* out,
                  std::string* error);

// Decodes every accessor of the file once (validation of unreferenced ones too).
bool CheckAllAccessors(const Document& doc, std::string* error);

// Number of accessors (0 when absent).
size_t AccessorCount(const Document& doc);

}  // namespace posecast::anim::import::detail
