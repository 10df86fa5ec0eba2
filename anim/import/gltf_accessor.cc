#include "anim/import/gltf_accessor.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace posecast::anim::import::detail {
namespace {

// Accessors without a bufferView are zero-filled in memory: cap them so a few bytes of JSON
// cannot demand gigabytes. Accessors backed by a view are bounded by the buffer itself.
constexpr uint64_t kMaxImplicitValues = uint64_t{1} << 20;

int ComponentSize(int type) {
  switch (type) {
    case kByte:
    case kUnsignedByte:
      return 1;
    case kShort:
    case kUnsignedShort:
      return 2;
    case kUnsignedInt:
    case kFloat:
      return 4;
    default:
      return 0;
  }
}

int ComponentsOf(const std::string& type, int* columns) {
  *columns = 1;
  if (type == "SCALAR") return 1;
  if (type == "VEC2") return 2;
  if (type == "VEC3") return 3;
  if (type == "VEC4") return 4;
  if (type == "MAT2") return *columns = 2, 4;
  if (type == "MAT3") return *columns = 3, 9;
  if (type == "MAT4") return *columns = 4, 16;
  return 0;
}

double Decode(const uint8_t* p, int type, bool normalized) {
  switch (type) {
    case kByte: {
      int8_t v;
      std::memcpy(&v, p, 1);
      return normalized ? std::max(v / 127.0, -1.0) : v;
    }
    case kUnsignedByte:
      return normalized ? p[0] / 255.0 : p[0];
    case kShort: {
      int16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? std::max(v / 32767.0, -1.0) : v;
    }
    case kUnsignedShort: {
      uint16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? v / 65535.0 : v;
    }
    case kUnsignedInt: {
      uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    default: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
  }
}

struct ViewRef {
  const uint8_t* data = nullptr;
  uint64_t length = 0;
  uint64_t stride = 0;  // 0 when the view declares none
};

// The view's bytes (ranges were checked by LoadDocument).
ViewRef View(const Document& doc, int index) {
  const Json& v = Element(doc.root, "bufferViews", static_cast<size_t>(index));
  const size_t buffer = v["buffer"].get<size_t>();
  const uint64_t offset = v.contains("byteOffset") ? v["byteOffset"].get<uint64_t>() : 0;
  ViewRef ref;
  ref.data = doc.buffers[buffer].data() + offset;
  ref.length = v["byteLength"].get<uint64_t>();
  ref.stride = v.contains("byteStride") ? v["byteStride"].get<uint64_t>() : 0;
  return ref;
}

size_t ViewCount(const Document& doc) {
  const Json* views = Member(doc.root, "bufferViews");
  return views == nullptr ? 0 : views->size();
}

}  // namespace

size_t AccessorCount(const Document& doc) {
  const Json* accessors = Member(doc.root, "accessors");
  return accessors == nullptr || !accessors->is_array() ? 0 : accessors->size();
}

bool ReadAccessor(const Document& doc, int index, const std::string& context, Accessor* out,
                  std::string* error) {
  const std::string path = Path("accessors", static_cast<size_t>(index));
  const std::string prefix = context.empty() ? path : context + ": " + path;
  const Json& a = Element(doc.root, "accessors", static_cast<size_t>(index));
  auto fail = [&](const std::string& message) {
    *error = prefix + ": " + message;
    return false;
  };
  if (!a.is_object()) return fail("not an object");
  std::string sub_error;
  auto failed = [&]() {
    // Errors from the readers carry "accessors[i].key: ..."; add the reference context.
    *error = context.empty() ? sub_error : context + ": " + sub_error;
    return false;
  };
  uint64_t component_type = 0, count = 0, byte_offset = 0;
  std::string type;
  int view = -1;
  bool normalized = false;
  if (!ReadUint(a, "componentType", path, true, 1u << 20, &component_type, &sub_error) ||
      !ReadUint(a, "count", path, true, UINT32_MAX, &count, &sub_error) ||
      !ReadUint(a, "byteOffset", path, false, UINT32_MAX, &byte_offset, &sub_error) ||
      !ReadString(a, "type", path, true, &type, &sub_error) ||
      !ReadIndex(a, "bufferView", path, false, ViewCount(doc), "bufferViews", &view, &sub_error) ||
      !ReadBool(a, "normalized", path, &normalized, &sub_error)) {
    return failed();
  }
  const int ctype = static_cast<int>(component_type);
  const int csize = ComponentSize(ctype);
  if (csize == 0) return fail("componentType " + std::to_string(component_type) + " is not allowed");
  int columns = 1;
  const int components = ComponentsOf(type, &columns);
  if (components == 0) return fail("type '" + type + "' is not allowed");
  if (count == 0) return fail("count must be at least 1");
  if (normalized && (ctype == kFloat || ctype == kUnsignedInt)) {
    return fail("normalized is not allowed for this componentType");
  }
  const uint64_t total = count * static_cast<uint64_t>(components);
  out->component_type = ctype;
  out->components = components;
  out->count = count;
  out->normalized = normalized;
  out->values.clear();

  // Matrix columns start on 4-byte boundaries (MAT2/MAT3 of bytes, MAT3 of shorts).
  const int rows = components / columns;
  const uint64_t column_bytes =
      columns > 1 ? (static_cast<uint64_t>(rows * csize) + 3) & ~uint64_t{3}
                  : static_cast<uint64_t>(rows * csize);
  const uint64_t element_bytes = column_bytes * static_cast<uint64_t>(columns);

  auto decode_element = [&](const uint8_t* p, double* dst) {
    for (int c = 0; c < columns; ++c) {
      for (int r = 0; r < rows; ++r) {
        dst[c * rows + r] = Decode(p + c * column_bytes + static_cast<uint64_t>(r * csize), ctype,
                                   normalized);
      }
    }
  };

  if (view >= 0) {
    const ViewRef ref = View(doc, view);
    const uint64_t stride = ref.stride != 0 ? ref.stride : element_bytes;
    if (ref.stride != 0 && ref.stride < element_bytes) {
      return fail("bufferViews[" + std::to_string(view) + "].byteStride " +
                  std::to_string(ref.stride) + " is smaller than the element (" +
                  std::to_string(element_bytes) + " bytes)");
    }
    const uint64_t end = byte_offset + stride * (count - 1) + element_bytes;
    if (end > ref.length) {
      return fail("byteOffset " + std::to_string(byte_offset) + " + " + std::to_string(count) +
                  " elements of " + std::to_string(element_bytes) + " bytes (stride " +
                  std::to_string(stride) + ") runs past bufferViews[" + std::to_string(view) +
                  "] (byteLength " + std::to_string(ref.length) + ")");
    }
    out->values.resize(total);
    for (uint64_t e = 0; e < count; ++e) {
      decode_element(ref.data + byte_offset + e * stride, &out->values[e * components]);
    }
  } else {
    if (byte_offset != 0) return fail("byteOffset without a bufferView");
    if (total > kMaxImplicitValues) {
      return fail("count " + std::to_string(count) + " is too large for an accessor without a "
                  "bufferView");
    }
    out->values.assign(total, 0.0);
  }

  if (const Json* sparse = Member(a, "sparse"); sparse != nullptr) {
    const std::string spath = Path(path, "sparse");
    if (!sparse->is_object()) return fail("sparse: not an object");
    const Json* indices = nullptr;
    const Json* values = nullptr;
    uint64_t scount = 0, itype = 0, ioffset = 0, voffset = 0;
    int iview = -1, vview = -1;
    if (!ReadUint(*sparse, "count", spath, true, UINT32_MAX, &scount, &sub_error) ||
        !ReadObject(*sparse, "indices", spath, true, &indices, &sub_error) ||
        !ReadObject(*sparse, "values", spath, true, &values, &sub_error)) {
      return failed();
    }
    const std::string ipath = Path(spath, "indices");
    const std::string vpath = Path(spath, "values");
    if (!ReadIndex(*indices, "bufferView", ipath, true, ViewCount(doc), "bufferViews", &iview,
                   &sub_error) ||
        !ReadUint(*indices, "byteOffset", ipath, false, UINT32_MAX, &ioffset, &sub_error) ||
        !ReadUint(*indices, "componentType", ipath, true, 1u << 20, &itype, &sub_error) ||
        !ReadIndex(*values, "bufferView", vpath, true, ViewCount(doc), "bufferViews", &vview,
                   &sub_error) ||
        !ReadUint(*values, "byteOffset", vpath, false, UINT32_MAX, &voffset, &sub_error)) {
      return failed();
    }
    if (scount == 0 || scount > count) {
      return fail("sparse.count " + std::to_string(scount) + " must be in [1, " +
                  std::to_string(count) + "]");
    }
    const int isize = ComponentSize(static_cast<int>(itype));
    if (itype != kUnsignedByte && itype != kUnsignedShort && itype != kUnsignedInt) {
      return fail("sparse.indices.componentType " + std::to_string(itype) +
                  " must be an unsigned integer type");
    }
    const ViewRef iref = View(doc, iview);
    const ViewRef vref = View(doc, vview);
    if (ioffset + scount * static_cast<uint64_t>(isize) > iref.length) {
      return fail("sparse.indices run past bufferViews[" + std::to_string(iview) + "]");
    }
    if (voffset + scount * element_bytes > vref.length) {
      return fail("sparse.values run past bufferViews[" + std::to_string(vview) + "]");
    }
    int64_t previous = -1;
    for (uint64_t s = 0; s < scount; ++s) {
      const auto target = static_cast<int64_t>(
          Decode(iref.data + ioffset + s * static_cast<uint64_t>(isize), static_cast<int>(itype),
                 false));
      if (target <= previous || static_cast<uint64_t>(target) >= count) {
        return fail("sparse.indices[" + std::to_string(s) + "] = " + std::to_string(target) +
                    " is not strictly increasing below count " + std::to_string(count));
      }
      previous = target;
      decode_element(vref.data + voffset + s * element_bytes,
                     &out->values[static_cast<uint64_t>(target) * components]);
    }
  }

  for (uint64_t i = 0; i < total; ++i) {
    if (!std::isfinite(out->values[i])) {
      return fail("element " + std::to_string(i / components) + " component " +
                  std::to_string(i % components) + " is " +
                  (std::isnan(out->values[i]) ? "NaN" : "infinite"));
    }
  }
  return true;
}

bool CheckAllAccessors(const Document& doc, std::string* error) {
  size_t count = 0;
  if (!TopLevelCount(doc.root, "accessors", &count, error)) return false;
  Accessor scratch;
  for (size_t i = 0; i < count; ++i) {
    if (!ReadAccessor(doc, static_cast<int>(i), "", &scratch, error)) return false;
  }
  return true;
}

}  // namespace posecast::anim::import::detail
