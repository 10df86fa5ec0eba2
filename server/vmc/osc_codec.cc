#include "server/vmc/osc_codec.h"

#include <lo/lo.h>

#include <cstring>
#include <string>

namespace posecast::vmc {
namespace {

constexpr int kMaxBundleDepth = 8;
// LO_TT_IMMEDIATE is a C compound literal, which C++ does not have.
constexpr lo_timetag kImmediate = {0u, 1u};

uint32_t ReadBigEndian32(const uint8_t* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | uint32_t{p[3]};
}

// liblo's argv points into the message's data, 4-byte aligned; lo_arg is a union with 8-byte
// members, so reading a member through it is a misaligned access: copy the bytes instead.
float Float(const lo_arg* a) {
  float v;
  std::memcpy(&v, a, sizeof v);
  return v;
}
int32_t Int(const lo_arg* a) {
  int32_t v;
  std::memcpy(&v, a, sizeof v);
  return v;
}
const char* String(const lo_arg* a) { return reinterpret_cast<const char*>(a); }

// Fills `out` from a message's arguments when its address is VMC input and the arguments fit.
bool ToVmc(std::string_view path, lo_message m, VmcMessage* out) {
  const char* types = lo_message_get_types(m);
  const int argc = lo_message_get_argc(m);
  lo_arg** argv = lo_message_get_argv(m);
  const std::string_view t = types == nullptr ? std::string_view() : std::string_view(types);
  auto starts = [&t](std::string_view prefix) { return t.substr(0, prefix.size()) == prefix; };
  if (path == "/VMC/Ext/Bone/Pos" || path == "/VMC/Ext/Root/Pos") {
    if (argc < 8 || !starts("sfffffff")) return false;
    out->kind =
        path == "/VMC/Ext/Bone/Pos" ? VmcMessage::Kind::kBonePos : VmcMessage::Kind::kRootPos;
    out->name = String(argv[0]);
    out->position = glm::vec3(Float(argv[1]), Float(argv[2]), Float(argv[3]));
    out->rotation = glm::quat(Float(argv[7]), Float(argv[4]), Float(argv[5]), Float(argv[6]));
    return true;
  }
  if (path == "/VMC/Ext/Blend/Val") {
    if (argc < 2 || !starts("sf")) return false;
    out->kind = VmcMessage::Kind::kBlendVal;
    out->name = String(argv[0]);
    out->value = Float(argv[1]);
    return true;
  }
  if (path == "/VMC/Ext/Blend/Apply") {
    out->kind = VmcMessage::Kind::kBlendApply;
    return true;
  }
  if (path == "/VMC/Ext/OK") {
    if (argc < 1 || !starts("i")) return false;
    out->kind = VmcMessage::Kind::kOk;
    out->loaded = Int(argv[0]);
    return true;
  }
  if (path == "/VMC/Ext/T") {
    if (argc < 1 || !starts("f")) return false;
    out->kind = VmcMessage::Kind::kTime;
    out->value = Float(argv[0]);
    return true;
  }
  return false;
}

class Reader {
 public:
  explicit Reader(const std::function<void(const VmcMessage&)>& on_message)
      : on_message_(on_message) {}
  ParseStats stats;

  void Packet(const uint8_t* data, size_t size, int depth) {
    if (size >= 8 && std::memcmp(data, "#bundle", 8) == 0) {
      Bundle(data, size, depth);
    } else {
      Message(data, size);
    }
  }

 private:
  // "#bundle\0", an 8-byte time tag, then elements: a big-endian int32 size and that many bytes.
  void Bundle(const uint8_t* data, size_t size, int depth) {
    if (depth >= kMaxBundleDepth || size < 16) {
      ++stats.malformed;
      return;
    }
    size_t at = 16;
    while (at < size) {
      if (size - at < 4) {
        ++stats.malformed;
        return;
      }
      const uint32_t length = ReadBigEndian32(data + at);
      at += 4;
      if (length == 0 || length % 4 != 0 || length > size - at) {
        ++stats.malformed;
        return;
      }
      Packet(data + at, length, depth + 1);
      at += length;
    }
  }

  void Message(const uint8_t* data, size_t size) {
    if (size == 0 || size % 4 != 0 || size > (1u << 16)) {
      ++stats.malformed;
      return;
    }
    // liblo validates and byte-swaps its own copy; the path it leaves to lo_get_path.
    scratch_.assign(data, data + size);
    int result = 0;
    lo_message m = lo_message_deserialise(scratch_.data(), scratch_.size(), &result);
    if (m == nullptr) {
      ++stats.malformed;
      return;
    }
    ++stats.messages;
    const char* path = lo_get_path(scratch_.data(), static_cast<ssize_t>(scratch_.size()));
    VmcMessage vmc;
    if (path != nullptr && ToVmc(path, m, &vmc) && vmc.name.size() <= kMaxVmcNameBytes) {
      ++stats.vmc;
      on_message_(vmc);
    } else {
      ++stats.ignored;
    }
    lo_message_free(m);
  }

  const std::function<void(const VmcMessage&)>& on_message_;
  std::vector<uint8_t> scratch_;
};

}  // namespace

ParseStats ParseDatagram(std::span<const uint8_t> datagram,
                         const std::function<void(const VmcMessage&)>& on_message) {
  Reader reader(on_message);
  reader.Packet(datagram.data(), datagram.size(), 0);
  return reader.stats;
}

BundleWriter::BundleWriter(size_t max_bytes, Emit emit)
    : max_bytes_(max_bytes), emit_(std::move(emit)) {
  buffer_.reserve(max_bytes);
}

BundleWriter::~BundleWriter() {
  if (bundle_ != nullptr) lo_bundle_free_recursive(static_cast<lo_bundle>(bundle_));
}

void BundleWriter::Add(const char* path, void* message) {
  lo_message m = static_cast<lo_message>(message);
  const size_t bytes = 4 + lo_message_length(m, path);  // with its size field in the bundle
  if (bundle_ != nullptr && pending_bytes_ + bytes > max_bytes_) EmitPending();
  if (bundle_ == nullptr) {
    bundle_ = lo_bundle_new(kImmediate);
    pending_bytes_ = 16;  // "#bundle\0" and the time tag
  }
  lo_bundle_add_message(static_cast<lo_bundle>(bundle_), path, m);  // the bundle owns it now
  pending_bytes_ += bytes;
}

void BundleWriter::EmitPending() {
  if (bundle_ == nullptr) return;
  lo_bundle b = static_cast<lo_bundle>(bundle_);
  size_t size = lo_bundle_length(b);
  buffer_.resize(size);
  if (lo_bundle_serialise(b, buffer_.data(), &size) != nullptr) {
    emit_(std::span<const uint8_t>(buffer_.data(), size));
    emitted_ += size;
    ++datagrams_;
  }
  lo_bundle_free_recursive(b);
  bundle_ = nullptr;
  pending_bytes_ = 0;
}

size_t BundleWriter::Finish() {
  EmitPending();
  const size_t bytes = emitted_;
  emitted_ = 0;
  return bytes;
}

void BundleWriter::Ok(int32_t loaded) {
  lo_message m = lo_message_new();
  lo_message_add_int32(m, loaded);
  Add("/VMC/Ext/OK", m);
}

void BundleWriter::Time(float seconds) {
  lo_message m = lo_message_new();
  lo_message_add_float(m, seconds);
  Add("/VMC/Ext/T", m);
}

namespace {
void AddPose(lo_message m, std::string_view name, const glm::vec3& p, const glm::quat& q) {
  const std::string text(name.substr(0, kMaxVmcNameBytes));
  lo_message_add_string(m, text.c_str());
  lo_message_add_float(m, p.x);
  lo_message_add_float(m, p.y);
  lo_message_add_float(m, p.z);
  lo_message_add_float(m, q.x);
  lo_message_add_float(m, q.y);
  lo_message_add_float(m, q.z);
  lo_message_add_float(m, q.w);
}
}  // namespace

void BundleWriter::RootPos(const glm::vec3& p, const glm::quat& q) {
  lo_message m = lo_message_new();
  AddPose(m, "root", p, q);
  Add("/VMC/Ext/Root/Pos", m);
}

void BundleWriter::BonePos(std::string_view bone, const glm::vec3& p, const glm::quat& q) {
  lo_message m = lo_message_new();
  AddPose(m, bone, p, q);
  Add("/VMC/Ext/Bone/Pos", m);
}

void BundleWriter::BlendVal(std::string_view name, float value) {
  lo_message m = lo_message_new();
  const std::string text(name.substr(0, kMaxVmcNameBytes));
  lo_message_add_string(m, text.c_str());
  lo_message_add_float(m, value);
  Add("/VMC/Ext/Blend/Val", m);
}

void BundleWriter::BlendApply() { Add("/VMC/Ext/Blend/Apply", lo_message_new()); }

}  // namespace posecast::vmc
