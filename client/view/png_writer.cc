#include "client/view/png_writer.h"

#include <zlib.h>

#include <cstdio>

namespace posecast::view {
namespace {

void PutU32(std::vector<uint8_t>* out, uint32_t v) {
  out->push_back(static_cast<uint8_t>(v >> 24));
  out->push_back(static_cast<uint8_t>(v >> 16));
  out->push_back(static_cast<uint8_t>(v >> 8));
  out->push_back(static_cast<uint8_t>(v));
}

void PutChunk(std::vector<uint8_t>* out, const char type[4], const uint8_t* data, size_t size) {
  PutU32(out, static_cast<uint32_t>(size));
  const size_t type_at = out->size();
  out->insert(out->end(), type, type + 4);
  if (size > 0) out->insert(out->end(), data, data + size);
  const uLong crc = crc32(0L, out->data() + type_at, static_cast<uInt>(size + 4));
  PutU32(out, static_cast<uint32_t>(crc));
}

}  // namespace

bool EncodePng(std::span<const uint8_t> pixels, int width, int height, int channels,
               std::vector<uint8_t>* out, std::string* error) {
  if (width <= 0 || height <= 0 || (channels != 3 && channels != 4)) {
    *error = "PNG: bad image shape";
    return false;
  }
  const size_t row = static_cast<size_t>(width) * static_cast<size_t>(channels);
  if (pixels.size() != row * static_cast<size_t>(height)) {
    *error = "PNG: pixel buffer size does not match the image shape";
    return false;
  }
  std::vector<uint8_t> raw;
  raw.reserve((row + 1) * static_cast<size_t>(height));
  for (int y = 0; y < height; ++y) {
    raw.push_back(0);  // filter: none
    const uint8_t* src = pixels.data() + row * static_cast<size_t>(y);
    raw.insert(raw.end(), src, src + row);
  }
  uLongf packed_size = compressBound(static_cast<uLong>(raw.size()));
  std::vector<uint8_t> packed(packed_size);
  if (compress2(packed.data(), &packed_size, raw.data(), static_cast<uLong>(raw.size()), 6) != Z_OK) {
    *error = "PNG: zlib compress2 failed";
    return false;
  }
  out->assign({0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'});  // signature
  std::vector<uint8_t> header;
  PutU32(&header, static_cast<uint32_t>(width));
  PutU32(&header, static_cast<uint32_t>(height));
  header.push_back(8);                          // bit depth
  header.push_back(channels == 4 ? 6 : 2);      // colour type RGBA / RGB
  header.push_back(0);                          // compression
  header.push_back(0);                          // filter method
  header.push_back(0);                          // no interlace
  PutChunk(out, "IHDR", header.data(), header.size());
  PutChunk(out, "IDAT", packed.data(), packed_size);
  PutChunk(out, "IEND", nullptr, 0);
  return true;
}

bool WritePng(const std::filesystem::path& path, std::span<const uint8_t> pixels, int width,
              int height, int channels, std::string* error) {
  std::vector<uint8_t> bytes;
  if (!EncodePng(pixels, width, height, channels, &bytes, error)) return false;
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) {
    *error = "cannot write " + path.string();
    return false;
  }
  const bool ok = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  const bool closed = std::fclose(f) == 0;
  if (!ok || !closed) {
    *error = "short write to " + path.string();
    return false;
  }
  return true;
}

}  // namespace posecast::view
