// GLB container, JSON syntax, buffer / bufferView / image ranges, then tinygltf for the buffers.
// Debian's tinygltf 2.7.0 is a prebuilt library we cannot patch: its GLB reader trusts chunk
// lengths, and it indexes buffers for image views without range checks. So everything it could
// trip on is checked here first, and it only ever sees a GLB rebuilt with exact chunk sizes.
#include "anim/import/gltf_document.h"

#include <tiny_gltf.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <system_error>

namespace posecast::anim::import::detail {
namespace {

constexpr uint32_t kGlbMagic = 0x46546C67;  // "glTF"
constexpr uint32_t kChunkJson = 0x4E4F534A;
constexpr uint32_t kChunkBin = 0x004E4942;
// JSON nesting deeper than this is refused before any parser (recursive ones included) sees it.
constexpr int kMaxJsonDepth = 64;
// Buffers larger than this are refused (tinygltf takes 32-bit lengths).
constexpr uint64_t kMaxBufferBytes = uint64_t{1} << 31;

uint32_t ReadU32(const uint8_t* p) {
  return uint32_t{p[0]} | (uint32_t{p[1]} << 8) | (uint32_t{p[2]} << 16) | (uint32_t{p[3]} << 24);
}

void AppendU32(std::vector<uint8_t>* out, uint32_t v) {
  for (int i = 0; i < 4; ++i) out->push_back(static_cast<uint8_t>(v >> (8 * i)));
}

// Finds nesting depth without recursion; strings (with escapes) do not count.
bool CheckDepth(std::string_view text, std::string* error) {
  int depth = 0;
  bool in_string = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') {
        ++i;
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxJsonDepth) {
        *error = "JSON nests deeper than " + std::to_string(kMaxJsonDepth) + " levels (byte " +
                 std::to_string(i) + ")";
        return false;
      }
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return true;
}

const char* const kDataUriHeaders[] = {
    "data:application/octet-stream;base64,", "data:application/gltf-buffer;base64,",
    "data:image/jpeg;base64,",  "data:image/png;base64,", "data:image/bmp;base64,",
    "data:image/gif;base64,",   "data:text/plain;base64,"};

bool IsBase64Char(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '+' ||
         c == '/';
}

// Decoded size of a data URI the way tinygltf decodes it (stops at '=' or a foreign byte);
// -1 when the URI is not one tinygltf accepts.
int64_t DataUriSize(const std::string& uri) {
  for (const char* header : kDataUriHeaders) {
    const size_t len = std::strlen(header);
    if (uri.compare(0, len, header) == 0) {
      uint64_t n = 0;
      for (size_t i = len; i < uri.size() && IsBase64Char(uri[i]); ++i) ++n;
      return static_cast<int64_t>((n / 4) * 3 + (n % 4 > 1 ? n % 4 - 1 : 0));
    }
  }
  return -1;
}

std::string UrlDecode(const std::string& s) {
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size() && std::isxdigit(static_cast<unsigned char>(s[i + 1])) &&
        std::isxdigit(static_cast<unsigned char>(s[i + 2]))) {
      out.push_back(static_cast<char>(std::stoi(s.substr(i + 1, 2), nullptr, 16)));
      i += 2;
    } else {
      out.push_back(s[i]);
    }
  }
  return out;
}

// File access for tinygltf: regular files only (never devices or fifos), nothing when the
// asset came from memory, never writes.
struct FsPolicy {
  bool allow = false;
};

bool PolicyAllows(const std::string& path, void* user) {
  const auto* policy = static_cast<const FsPolicy*>(user);
  std::error_code ec;
  return policy->allow && std::filesystem::is_regular_file(path, ec) &&
         std::filesystem::file_size(path, ec) <= kMaxBufferBytes && !ec;
}

bool FsFileExists(const std::string& path, void* user) { return PolicyAllows(path, user); }
std::string FsExpand(const std::string& path, void*) { return path; }
bool FsRead(std::vector<unsigned char>* out, std::string* err, const std::string& path,
            void* user) {
  if (!PolicyAllows(path, user)) {
    if (err) *err = "not a readable regular file";
    return false;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    if (err) *err = "cannot open";
    return false;
  }
  out->assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return true;
}
bool FsWrite(std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
  if (err) *err = "writing is disabled";
  return false;
}
// Images are never needed: accept them without decoding.
bool SkipImage(tinygltf::Image*, const int, std::string*, std::string*, int, int,
               const unsigned char*, int, void*) {
  return true;
}

std::string FirstLine(const std::string& s) {
  std::string line = s.substr(0, s.find('\n'));
  if (line.size() > 200) line = line.substr(0, 200) + "...";
  return line;
}

struct Container {
  std::string_view json;
  std::span<const uint8_t> bin;
  bool is_glb = false;
  bool has_bin = false;
};

bool ParseGlb(std::span<const uint8_t> bytes, Container* c, std::vector<std::string>* warnings,
              std::string* error) {
  if (bytes.size() < 12) {
    *error = "GLB header: truncated (" + std::to_string(bytes.size()) + " bytes)";
    return false;
  }
  const uint32_t version = ReadU32(bytes.data() + 4);
  const uint32_t length = ReadU32(bytes.data() + 8);
  if (version != 2) {
    *error = "GLB header: version " + std::to_string(version) + " is not 2";
    return false;
  }
  if (length > bytes.size()) {
    *error = "GLB header: length " + std::to_string(length) + " but the file has only " +
             std::to_string(bytes.size()) + " bytes (truncated)";
    return false;
  }
  if (length < bytes.size()) {
    warnings->push_back("GLB header: " + std::to_string(bytes.size() - length) +
                        " bytes after the declared length ignored");
  }
  size_t offset = 12;
  int chunk = 0;
  while (offset < length) {
    const std::string where = "GLB chunk " + std::to_string(chunk);
    if (length - offset < 8) {
      *error = where + ": truncated chunk header at byte " + std::to_string(offset);
      return false;
    }
    const uint32_t chunk_length = ReadU32(bytes.data() + offset);
    const uint32_t chunk_type = ReadU32(bytes.data() + offset + 4);
    offset += 8;
    if (chunk_length > length - offset) {
      *error = where + ": length " + std::to_string(chunk_length) + " runs past the end (" +
               std::to_string(length - offset) + " bytes left)";
      return false;
    }
    const std::span<const uint8_t> data = bytes.subspan(offset, chunk_length);
    if (chunk == 0) {
      if (chunk_type != kChunkJson) {
        *error = where + ": first chunk is not JSON";
        return false;
      }
      c->json = std::string_view(reinterpret_cast<const char*>(data.data()), data.size());
      // Some writers pad with NULs instead of spaces.
      while (!c->json.empty() && (c->json.back() == '\0' || c->json.back() == ' ')) {
        c->json.remove_suffix(1);
      }
    } else if (chunk == 1 && chunk_type == kChunkBin) {
      c->bin = data;
      c->has_bin = true;
    } else if (chunk_type == kChunkJson || chunk_type == kChunkBin) {
      *error = where + ": unexpected second " + (chunk_type == kChunkJson ? "JSON" : "BIN") +
               " chunk";
      return false;
    }
    offset += chunk_length;
    ++chunk;
  }
  if (chunk == 0) {
    *error = "GLB: no JSON chunk";
    return false;
  }
  c->is_glb = true;
  return true;
}

bool CheckBuffers(const Json& root, const Container& c, const std::filesystem::path& base_dir,
                  bool allow_external, std::vector<uint64_t>* sizes, std::string* error) {
  size_t count = 0;
  if (!TopLevelCount(root, "buffers", &count, error)) return false;
  for (size_t i = 0; i < count; ++i) {
    const std::string path = Path("buffers", i);
    const Json& b = Element(root, "buffers", i);
    if (!b.is_object()) {
      *error = path + ": not an object";
      return false;
    }
    uint64_t length = 0;
    std::string uri;
    if (!ReadUint(b, "byteLength", path, true, kMaxBufferBytes, &length, error) ||
        !ReadString(b, "uri", path, false, &uri, error)) {
      return false;
    }
    if (length == 0) {
      *error = path + ".byteLength: must be at least 1";
      return false;
    }
    if (uri.empty()) {
      if (!c.is_glb || i != 0 || !c.has_bin) {
        *error = path + ": no uri (only the first buffer of a .glb with a BIN chunk may omit it)";
        return false;
      }
      if (length > c.bin.size()) {
        *error = path + ".byteLength: " + std::to_string(length) + " exceeds the GLB BIN chunk (" +
                 std::to_string(c.bin.size()) + " bytes)";
        return false;
      }
    } else if (uri.compare(0, 5, "data:") == 0) {
      const int64_t decoded = DataUriSize(uri);
      if (decoded < 0) {
        *error = path + ".uri: unsupported data URI (expected base64 with an octet-stream, "
                        "gltf-buffer, image or text media type)";
        return false;
      }
      if (static_cast<uint64_t>(decoded) != length) {
        *error = path + ": data URI holds " + std::to_string(decoded) + " bytes, byteLength is " +
                 std::to_string(length);
        return false;
      }
    } else {
      if (!allow_external) {
        *error = path + ".uri: external file '" + uri +
                 "' cannot be resolved for an asset loaded from memory";
        return false;
      }
      const std::filesystem::path file = base_dir / UrlDecode(uri);
      std::error_code ec;
      if (!std::filesystem::is_regular_file(file, ec)) {
        *error = path + ".uri: cannot open '" + file.string() + "'";
        return false;
      }
      const uint64_t size = std::filesystem::file_size(file, ec);
      if (ec || size != length) {
        *error = path + ": file '" + file.string() + "' has " + std::to_string(size) +
                 " bytes, byteLength is " + std::to_string(length);
        return false;
      }
    }
    sizes->push_back(length);
  }
  return true;
}

bool CheckBufferViews(const Json& root, const std::vector<uint64_t>& buffer_sizes,
                      std::string* error) {
  size_t count = 0;
  if (!TopLevelCount(root, "bufferViews", &count, error)) return false;
  for (size_t i = 0; i < count; ++i) {
    const std::string path = Path("bufferViews", i);
    const Json& v = Element(root, "bufferViews", i);
    if (!v.is_object()) {
      *error = path + ": not an object";
      return false;
    }
    int buffer = -1;
    uint64_t offset = 0, length = 0, stride = 0;
    if (!ReadIndex(v, "buffer", path, true, buffer_sizes.size(), "buffers", &buffer, error) ||
        !ReadUint(v, "byteOffset", path, false, kMaxBufferBytes, &offset, error) ||
        !ReadUint(v, "byteLength", path, true, kMaxBufferBytes, &length, error) ||
        !ReadUint(v, "byteStride", path, false, 252, &stride, error)) {
      return false;
    }
    if (length == 0) {
      *error = path + ".byteLength: must be at least 1";
      return false;
    }
    if (Member(v, "byteStride") != nullptr && (stride < 4 || stride % 4 != 0)) {
      *error = path + ".byteStride: " + std::to_string(stride) + " is not a multiple of 4 in [4, 252]";
      return false;
    }
    const uint64_t size = buffer_sizes[static_cast<size_t>(buffer)];
    if (offset + length > size) {
      *error = path + ": byteOffset " + std::to_string(offset) + " + byteLength " +
               std::to_string(length) + " runs past buffers[" + std::to_string(buffer) + "] (" +
               std::to_string(size) + " bytes)";
      return false;
    }
  }
  size_t images = 0;
  if (!TopLevelCount(root, "images", &images, error)) return false;
  for (size_t i = 0; i < images; ++i) {
    const Json& image = Element(root, "images", i);
    if (!image.is_object()) {
      *error = Path("images", i) + ": not an object";
      return false;
    }
    int view = -1;
    if (!ReadIndex(image, "bufferView", Path("images", i), false, count, "bufferViews", &view,
                   error)) {
      return false;
    }
  }
  return true;
}

}  // namespace

bool LoadDocument(std::span<const uint8_t> bytes, const std::filesystem::path& base_dir,
                  bool allow_external, Document* doc, std::string* error) {
  Container c;
  if (bytes.size() >= 4 && ReadU32(bytes.data()) == kGlbMagic) {
    if (!ParseGlb(bytes, &c, &doc->warnings, error)) return false;
  } else {
    c.json = std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  }
  if (c.json.empty()) {
    *error = "empty JSON";
    return false;
  }
  if (!CheckDepth(c.json, error)) return false;
  doc->root = Json::parse(c.json.begin(), c.json.end(), nullptr, /*allow_exceptions=*/false);
  if (doc->root.is_discarded()) {
    // Re-run with a SAX handler that records where parsing stopped, without exceptions.
    struct Where : nlohmann::json_sax<Json> {
      size_t position = 0;
      std::string message;
      bool null() override { return true; }
      bool boolean(bool) override { return true; }
      bool number_integer(number_integer_t) override { return true; }
      bool number_unsigned(number_unsigned_t) override { return true; }
      bool number_float(number_float_t, const string_t&) override { return true; }
      bool string(string_t&) override { return true; }
      bool binary(binary_t&) override { return true; }
      bool start_object(std::size_t) override { return true; }
      bool key(string_t&) override { return true; }
      bool end_object() override { return true; }
      bool start_array(std::size_t) override { return true; }
      bool end_array() override { return true; }
      bool parse_error(std::size_t pos, const std::string&,
                       const nlohmann::detail::exception& e) override {
        position = pos;
        message = e.what();
        return false;
      }
    } where;
    Json::sax_parse(c.json.begin(), c.json.end(), &where, nlohmann::detail::input_format_t::json,
                    /*strict=*/true);
    // nlohmann's text reads "[json.exception.parse_error.101] parse error at line 1, column
    // 9: syntax error ..."; keep the part after the location.
    std::string detail = where.message;
    if (const size_t column = detail.find("column "); column != std::string::npos) {
      if (const size_t colon = detail.find(": ", column); colon != std::string::npos) {
        detail = detail.substr(colon + 2);
      }
    }
    *error = "malformed JSON at byte " + std::to_string(where.position) + ": " + FirstLine(detail);
    return false;
  }
  const Json& root = doc->root;
  if (!root.is_object()) {
    *error = "JSON root is not an object";
    return false;
  }
  const Json* asset = nullptr;
  std::string version;
  if (!ReadObject(root, "asset", "", true, &asset, error) ||
      !ReadString(*asset, "version", "asset", true, &version, error)) {
    return false;
  }
  if (version.compare(0, 2, "2.") != 0) {
    *error = "asset.version: '" + version + "' is not glTF 2.x";
    return false;
  }
  std::vector<uint64_t> sizes;
  if (!CheckBuffers(root, c, base_dir, allow_external, &sizes, error) ||
      !CheckBufferViews(root, sizes, error)) {
    return false;
  }

  // tinygltf decodes the buffers (data URIs, the BIN chunk, external files) and nothing else:
  // it gets only the checked asset and buffers, in JSON text or in a GLB rebuilt with exact,
  // padded chunk lengths, so neither its partial checks nor its silent drops can matter. All
  // other structure is read by our own checked readers, which name the exact glTF path.
  const std::string mini =
      Json{{"asset", root["asset"]}, {"buffers", root.contains("buffers") ? root["buffers"] : Json::array()}}
          .dump();
  c.json = mini;
  tinygltf::TinyGLTF loader;
  FsPolicy policy{allow_external};
  loader.SetFsCallbacks(tinygltf::FsCallbacks{&FsFileExists, &FsExpand, &FsRead, &FsWrite, &policy});
  loader.SetImageLoader(&SkipImage, nullptr);
  tinygltf::Model model;
  std::string err, warn;
  bool ok = false;
  const std::string base = base_dir.string();
  try {
    if (c.is_glb) {
      std::vector<uint8_t> glb;
      const uint32_t json_padded = static_cast<uint32_t>((c.json.size() + 3) & ~size_t{3});
      const uint32_t bin_padded = static_cast<uint32_t>((c.bin.size() + 3) & ~size_t{3});
      const uint32_t total = 12 + 8 + json_padded + (c.has_bin ? 8 + bin_padded : 0);
      glb.reserve(total);
      AppendU32(&glb, kGlbMagic);
      AppendU32(&glb, 2);
      AppendU32(&glb, total);
      AppendU32(&glb, json_padded);
      AppendU32(&glb, kChunkJson);
      glb.insert(glb.end(), c.json.begin(), c.json.end());
      glb.resize(20 + json_padded, ' ');
      if (c.has_bin) {
        AppendU32(&glb, bin_padded);
        AppendU32(&glb, kChunkBin);
        glb.insert(glb.end(), c.bin.begin(), c.bin.end());
        glb.resize(total, 0);
      }
      ok = loader.LoadBinaryFromMemory(&model, &err, &warn, glb.data(), total, base);
    } else {
      ok = loader.LoadASCIIFromString(&model, &err, &warn, c.json.data(),
                                      static_cast<unsigned int>(c.json.size()), base);
    }
  } catch (const std::exception& e) {
    err = e.what();
    ok = false;
  } catch (...) {
    err = "unknown failure";
    ok = false;
  }
  if (!ok) {
    *error = "tinygltf: " + FirstLine(err.empty() ? "load failed" : err);
    return false;
  }
  if (model.buffers.size() != sizes.size()) {
    *error = "buffers: tinygltf loaded " + std::to_string(model.buffers.size()) + " of " +
             std::to_string(sizes.size());
    return false;
  }
  doc->buffers.resize(sizes.size());
  for (size_t i = 0; i < sizes.size(); ++i) {
    if (model.buffers[i].data.size() != sizes[i]) {
      *error = Path("buffers", i) + ": loaded " + std::to_string(model.buffers[i].data.size()) +
               " bytes, byteLength is " + std::to_string(sizes[i]);
      return false;
    }
    doc->buffers[i] = std::move(model.buffers[i].data);
  }
  return true;
}

std::string IndexName(size_t index) {
  std::string name(1, '#');
  name.append(std::to_string(index));
  return name;
}

std::string Path(const std::string& base, const char* member) {
  return base.empty() ? std::string(member) : base + "." + member;
}

std::string Path(const std::string& base, size_t index) {
  return base + "[" + std::to_string(index) + "]";
}

const Json* Member(const Json& object, const char* key) {
  if (!object.is_object()) return nullptr;
  const auto it = object.find(key);
  return it == object.end() ? nullptr : &*it;
}

namespace {
bool Missing(const std::string& path, const char* key, std::string* error) {
  *error = Path(path, key) + ": required but missing";
  return false;
}
}  // namespace

bool ReadArray(const Json& object, const char* key, const std::string& path, bool required,
               const Json** out, std::string* error) {
  const Json* m = Member(object, key);
  if (m == nullptr) return required ? Missing(path, key, error) : true;
  if (!m->is_array()) {
    *error = Path(path, key) + ": not an array";
    return false;
  }
  *out = m;
  return true;
}

bool ReadObject(const Json& object, const char* key, const std::string& path, bool required,
                const Json** out, std::string* error) {
  const Json* m = Member(object, key);
  if (m == nullptr) return required ? Missing(path, key, error) : true;
  if (!m->is_object()) {
    *error = Path(path, key) + ": not an object";
    return false;
  }
  *out = m;
  return true;
}

namespace {
// Integers, also written as integral floats (5.0).
bool AsUint(const Json& v, uint64_t max, uint64_t* out) {
  if (v.is_number_unsigned()) {
    *out = v.get<uint64_t>();
  } else if (v.is_number_integer()) {
    return false;  // negative
  } else if (v.is_number_float()) {
    const double d = v.get<double>();
    if (!(d >= 0.0) || d > 9.0e15 || std::floor(d) != d) return false;
    *out = static_cast<uint64_t>(d);
  } else {
    return false;
  }
  return *out <= max;
}
}  // namespace

bool ReadUint(const Json& object, const char* key, const std::string& path, bool required,
              uint64_t max, uint64_t* out, std::string* error) {
  const Json* m = Member(object, key);
  if (m == nullptr) return required ? Missing(path, key, error) : true;
  if (!AsUint(*m, max, out)) {
    *error = Path(path, key) + ": " + m->dump() + " is not an integer in [0, " +
             std::to_string(max) + "]";
    return false;
  }
  return true;
}

bool ReadIndex(const Json& object, const char* key, const std::string& path, bool required,
               size_t count, const char* what, int* out, std::string* error) {
  const Json* m = Member(object, key);
  if (m == nullptr) return required ? Missing(path, key, error) : true;
  uint64_t v = 0;
  if (!AsUint(*m, UINT32_MAX, &v) || v >= count) {
    *error = Path(path, key) + ": index " + m->dump() + " out of range (" + std::to_string(count) +
             " " + what + ")";
    return false;
  }
  *out = static_cast<int>(v);
  return true;
}

bool ReadString(const Json& object, const char* key, const std::string& path, bool required,
                std::string* out, std::string* error) {
  const Json* m = Member(object, key);
  if (m == nullptr) return required ? Missing(path, key, error) : true;
  if (!m->is_string()) {
    *error = Path(path, key) + ": not a string";
    return false;
  }
  *out = m->get<std::string>();
  return true;
}

bool ReadBool(const Json& object, const char* key, const std::string& path, bool* out,
              std::string* error) {
  const Json* m = Member(object, key);
  if (m == nullptr) return true;
  if (!m->is_boolean()) {
    *error = Path(path, key) + ": not a boolean";
    return false;
  }
  *out = m->get<bool>();
  return true;
}

bool ReadNumbers(const Json& object, const char* key, const std::string& path, size_t size,
                 std::vector<double>* out, std::string* error) {
  const Json* m = Member(object, key);
  if (m == nullptr) return true;
  if (!m->is_array() || (size != 0 && m->size() != size)) {
    *error = Path(path, key) + ": expected an array of " +
             (size != 0 ? std::to_string(size) + " " : std::string()) + "numbers";
    return false;
  }
  out->clear();
  for (size_t i = 0; i < m->size(); ++i) {
    const Json& e = (*m)[i];
    // Stored as float later: anything beyond float range would become infinite.
    if (!e.is_number() || !(std::fabs(e.get<double>()) <= 3.0e38)) {
      *error = Path(Path(path, key), i) + ": not a finite number in float range";
      return false;
    }
    out->push_back(e.get<double>());
  }
  return true;
}

bool TopLevelCount(const Json& root, const char* key, size_t* count, std::string* error) {
  const Json* array = nullptr;
  if (!ReadArray(root, key, "", false, &array, error)) return false;
  *count = array == nullptr ? 0 : array->size();
  return true;
}

const Json& Element(const Json& root, const char* key, size_t index) {
  return root[key][index];
}

}  // namespace posecast::anim::import::detail
