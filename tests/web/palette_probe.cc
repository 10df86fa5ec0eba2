// web_palette_probe HOST:PORT SECONDS: the C++ side of the browser test's palette comparison.
// Connects to a daemon with posecast::client as a viewer subscribed to compact frames and, for
// every compact block it decodes in that many seconds, prints one JSON line
//   {"tick":T,"entity":E,"model":[12 floats],"palette":[12 * joints floats]}
// with each matrix as 3x4 column-major (the wire's and the browser client's layout), so
// tests/web/web_test.mjs can hold the page's decode of the same ticks against the C++ client's.
// Exit 0 when at least one palette was printed, 1 otherwise (with the reason on stderr).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>

#include <nlohmann/json.hpp>

#include "client/lib/client.h"

namespace {

void Append(nlohmann::json& out, const glm::mat4& m) {
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 3; ++r) out.push_back(m[c][r]);
  }
}

}  // namespace

int main(int argc, char** argv) {
  using namespace posecast;
  if (argc != 3) {
    std::fprintf(stderr, "usage: web_palette_probe HOST:PORT SECONDS\n");
    return 2;
  }
  client::ClientOptions options;
  if (!client::ParseAddress(argv[1], &options.host, &options.port)) {
    std::fprintf(stderr, "web_palette_probe: '%s' is not HOST:PORT\n", argv[1]);
    return 2;
  }
  const double seconds = std::atof(argv[2]);
  if (!(seconds > 0 && seconds <= 60)) {
    std::fprintf(stderr, "web_palette_probe: SECONDS must be in (0, 60], got '%s'\n", argv[2]);
    return 2;
  }
  options.encoding = protocol::Encoding::kCompact;
  options.reconnect = false;
  options.client_name = "web_palette_probe";
  client::Client c(options);
  std::string error;
  if (!c.Connect(&error)) {
    std::fprintf(stderr, "web_palette_probe: connect: %s\n", error.c_str());
    return 1;
  }
  long printed = 0;
  c.on_frame = [&](const client::FrameInfo& info) {
    if (info.encoding != protocol::Encoding::kCompact) return;  // a raw fallback frame: exact, not a decode
    const client::EntityState* e = c.FindEntity(info.entity_id);
    const client::JitterBuffer::Frame* frame = e ? e->frames.Find(info.tick) : nullptr;
    if (frame == nullptr) return;
    nlohmann::json line = {{"tick", info.tick}, {"entity", info.entity_id}};
    nlohmann::json& model = line["model"] = nlohmann::json::array();
    Append(model, frame->model);
    nlohmann::json& palette = line["palette"] = nlohmann::json::array();
    for (const glm::mat4& m : frame->palette) Append(palette, m);
    std::cout << line.dump() << '\n';
    ++printed;
  };
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (!c.Poll(20)) {
      std::fprintf(stderr, "web_palette_probe: disconnected: %s\n", c.last_error().c_str());
      break;
    }
  }
  std::cout.flush();
  std::fprintf(stderr, "web_palette_probe: %ld palettes, %llu decode failures\n", printed,
               static_cast<unsigned long long>(c.decode_failures()));
  return printed > 0 ? 0 : 1;
}
