// posecast-view --connect HOST:PORT [--size WxH] [--headless --frames N --out DIR] [--hud]
//               [--cache DIR]
// The thin render client: lists the daemon's entities, fetches each rig's mesh by content hash
// (cached on disk), subscribes, and draws every entity skinned on the GPU. --headless renders
// offscreen through EGL (no display, no GLFW) and writes DIR/frame_NNNN.png + .json for N
// consecutive ticks. Flags are relied on by checks outside the project.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "client/cli/command_line.h"
#include "client/cli/values.h"
#include "client/lib/client.h"
#include "client/view/headless_context.h"
#include "client/view/png_writer.h"
#include "client/view/renderer.h"
#include "client/view/scene.h"
#include "client/view/viewer.h"
#include "client/view/window.h"

namespace posecast::view {
namespace {

using Clock = std::chrono::steady_clock;

constexpr const char* kSynopsis =
    "usage: posecast-view --connect HOST:PORT [--size WxH] [--headless --frames N --out DIR] "
    "[--hud]\n"
    "                     [--cache DIR] [--timeout S]";

struct Options {
  std::string connect;  // as given, for messages
  std::string host;
  uint16_t port = 0;
  int width = 640, height = 480;
  bool headless = false;
  int frames = 0;
  std::string out;
  bool hud = false;
  std::optional<std::filesystem::path> cache;
  int timeout_s = 30;
};

bool ParseSize(const std::string& text, Options* o) {
  const size_t x = text.find('x');
  int64_t w = 0, h = 0;
  if (x == std::string::npos ||
      !cli::ParseCount(std::string_view(text).substr(0, x), 1, 8192, &w) ||
      !cli::ParseCount(std::string_view(text).substr(x + 1), 1, 8192, &h)) {
    return false;
  }
  o->width = static_cast<int>(w);
  o->height = static_cast<int>(h);
  return true;
}

void AddFlags(CLI::App& app, Options* o) {
  cli::AddValue<Options>(
      app, "--connect", o,
      [](const std::string& text, Options* out) {
        out->connect = text;
        return client::ParseAddress(text, &out->host, &out->port);
      },
      "HOST:PORT", "posecastd address (required)")
      ->required()
      ->type_name("HOST:PORT");
  cli::AddValue<Options>(app, "--size", o, ParseSize, "WxH (1..8192)",
                         "image/window size (default 640x480)")
      ->type_name("WxH");
  app.add_flag("--headless", o->headless, "render offscreen through EGL; never opens a display");
  cli::AddCount(app, "--frames", &o->frames, 1, 100000,
                "headless: write N consecutive ticks; window: close after N frames");
  app.add_option("--out", o->out, "headless: where frame_0000.png/.json ... go (created)")
      ->type_name("DIR");
  app.add_flag("--hud", o->hud,
               "draw a text line: frames/s, stream latency, entity names, problems");
  cli::AddValue<std::optional<std::filesystem::path>>(
      app, "--cache", &o->cache,
      [](const std::string& text, std::optional<std::filesystem::path>* out) {
        *out = std::filesystem::path(text);
        return true;
      },
      "a folder",
      "asset cache (default $XDG_CACHE_HOME/posecast/assets or\n~/.cache/posecast/assets)")
      ->type_name("DIR");
  cli::AddCount(app, "--timeout", &o->timeout_s, 1, 3600,
                "headless: seconds to wait for a mesh and a first palette (default 30)")
      ->type_name("S");
}

std::optional<std::filesystem::path> DefaultCache() {
  if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg != nullptr && *xdg != '\0') {
    return std::filesystem::path(xdg) / "posecast/assets";
  }
  if (const char* home = std::getenv("HOME"); home != nullptr && *home != '\0') {
    return std::filesystem::path(home) / ".cache/posecast/assets";
  }
  return std::nullopt;
}

// Frames per second and stream latency for the HUD.
struct HudStats {
  double fps = 0.0;
  double latency_ms = 0.0;
  bool have_latency = false;
  Clock::time_point last_frame = Clock::now();
  void Frame() {
    const Clock::time_point now = Clock::now();
    const double dt = std::chrono::duration<double>(now - last_frame).count();
    last_frame = now;
    if (dt > 0.0) fps = fps == 0.0 ? 1.0 / dt : 0.9 * fps + 0.1 / dt;
  }
};

void DrawHud(Renderer* renderer, const Viewer& viewer, const HudStats& stats, bool connected,
             int width, int height) {
  char line[160];
  if (stats.have_latency) {
    std::snprintf(line, sizeof line, "%.1f FPS  LATENCY %.1f MS  ", stats.fps, stats.latency_ms);
  } else {
    std::snprintf(line, sizeof line, "%.1f FPS  LATENCY -  ", stats.fps);
  }
  std::string text = line;
  if (!connected) text += "[DISCONNECTED] ";
  for (const std::string& name : viewer.entity_names()) text += name + " ";
  const int scale = height >= 400 ? 2 : 1;
  renderer->DrawText(text, 6, 6, scale, glm::vec3(0.95f), width, height);
  int y = 6 + 8 * scale;
  for (const std::string& message : viewer.messages()) {
    renderer->DrawText(message, 6, y, scale, glm::vec3(1.0f, 0.45f, 0.35f), width, height);
    y += 7 * scale;
  }
}

client::ClientOptions MakeClientOptions(const Options& o, const std::string& host, uint16_t port) {
  client::ClientOptions c;
  c.host = host;
  c.port = port;
  c.client_name = "posecast-view";
  c.reconnect = true;
  c.asset_cache_dir = o.cache ? o.cache : DefaultCache();
  // Headless mode renders every tick in order, possibly slower than real time: hold enough.
  if (o.headless) c.jitter_capacity = std::min(std::max(16, o.frames + 120), 2048);
  return c;
}

int RunHeadless(const Options& o, client::Client* client, HudStats* stats) {
  HeadlessContext context;
  std::string error;
  if (!context.Create(&error)) {
    std::fprintf(stderr, "posecast-view: headless OpenGL: %s\n", error.c_str());
    return 1;
  }
  Renderer renderer;
  Offscreen target;
  if (!renderer.Init(&error) || !target.Create(o.width, o.height, &error)) {
    std::fprintf(stderr, "posecast-view: %s\n", error.c_str());
    return 1;
  }
  std::error_code ec;
  std::filesystem::create_directories(o.out, ec);
  if (ec) {
    std::fprintf(stderr, "posecast-view: cannot create %s: %s\n", o.out.c_str(),
                 ec.message().c_str());
    return 1;
  }
  Viewer viewer(client, &renderer);
  const Clock::time_point deadline = Clock::now() + std::chrono::seconds(o.timeout_s);
  bool connected_once = false;
  std::string connect_error;
  // Wait for a mesh and a first palette.
  while (Clock::now() < deadline) {
    if (!connected_once) {
      connected_once = client->Connect(&connect_error);
      if (!connected_once) {
        std::this_thread::sleep_for(std::chrono::milliseconds(200));
        continue;
      }
      std::fprintf(stderr, "posecast-view: connected to %s\n", o.connect.c_str());
    }
    client->Poll(20);
    viewer.SyncEntities();
    bool ready = false;
    for (const ViewedEntity& e : viewer.entities()) {
      const client::EntityState* s = client->FindEntity(e.id);
      ready |= e.mesh >= 0 && s != nullptr && !s->frames.empty();
    }
    if (ready) break;
  }
  uint32_t first_tick = 0;
  bool have_first = false;
  for (const ViewedEntity& e : viewer.entities()) {
    const client::EntityState* s = client->FindEntity(e.id);
    if (e.mesh < 0 || s == nullptr || s->frames.empty()) continue;
    if (!have_first || static_cast<int32_t>(s->frames.newest_tick() - first_tick) > 0) {
      first_tick = s->frames.newest_tick();
      have_first = true;
    }
  }
  if (!have_first) {
    std::string why = !connected_once ? "could not connect to " + o.connect + ": " + connect_error
                      : viewer.entities().empty() ? "the daemon lists no entities"
                                                  : "no mesh and palette arrived";
    if (!viewer.messages().empty()) why += " (last problem: " + viewer.messages().back() + ")";
    std::fprintf(stderr, "posecast-view: nothing to render within %d s: %s\n", o.timeout_s,
                 why.c_str());
    return 1;
  }
  std::vector<uint8_t> rgb;
  for (int i = 0; i < o.frames; ++i) {
    const uint32_t tick = first_tick + static_cast<uint32_t>(i);
    const Clock::time_point wait_until = Clock::now() + std::chrono::seconds(5);
    // A daemon that vanished is not waited for: the last good poses are drawn meanwhile (the
    // client library keeps trying to reconnect inside Poll).
    while (!viewer.AllHaveTick(tick) && Clock::now() < wait_until) {
      if (!client->Poll(10)) break;
      viewer.SyncEntities();
    }
    if (!viewer.AllHaveTick(tick)) {
      viewer.Log("tick " + std::to_string(tick) + " did not arrive; drawing the last good poses");
    }
    client->Poll(0);
    viewer.UpdatePoses(static_cast<double>(tick));
    glm::mat4 view, proj;
    target.Bind();
    viewer.Render(o.width, o.height, OrbitCamera{}, &view, &proj);
    stats->Frame();
    if (o.hud) DrawHud(&renderer, viewer, *stats, client->connected(), o.width, o.height);
    target.ReadRgb(&rgb);
    char name[32];
    std::snprintf(name, sizeof name, "frame_%04d", i);
    const std::filesystem::path base = std::filesystem::path(o.out) / name;
    const std::vector<std::string> ids = viewer.entity_names();
    if (!WritePng(base.string() + ".png", rgb, o.width, o.height, 3, &error) ||
        !WriteFrameJson(base.string() + ".json", tick, view, proj, ids, &error)) {
      std::fprintf(stderr, "posecast-view: %s\n", error.c_str());
      return 1;
    }
  }
  std::fprintf(stderr, "posecast-view: wrote %d frames (ticks %u..%u) to %s\n", o.frames,
               first_tick, first_tick + static_cast<uint32_t>(o.frames - 1), o.out.c_str());
  return 0;
}

int RunWindow(const Options& o, client::Client* client, HudStats* stats) {
  Window window;
  std::string error;
  if (!window.Open(o.width, o.height, "posecast-view " + o.connect, &error)) {
    std::fprintf(stderr, "posecast-view: %s\n", error.c_str());
    return 1;
  }
  Renderer renderer;
  if (!renderer.Init(&error)) {
    std::fprintf(stderr, "posecast-view: %s\n", error.c_str());
    return 1;
  }
  Viewer viewer(client, &renderer);
  OrbitCamera camera;
  bool connected_once = false;
  Clock::time_point next_attempt = Clock::now();
  std::string last_connect_error;
  for (int frame = 0; !window.should_close() && (o.frames == 0 || frame < o.frames); ++frame) {
    if (!connected_once && Clock::now() >= next_attempt) {
      std::string connect_error;
      connected_once = client->Connect(&connect_error);
      if (!connected_once && connect_error != last_connect_error) {
        viewer.Log("connect: " + connect_error + " (retrying)");
        last_connect_error = connect_error;
      }
      next_attempt = Clock::now() + std::chrono::seconds(1);
    }
    if (connected_once) {
      client->Poll(0);
      viewer.SyncEntities();
      viewer.UpdatePoses(client->RenderTick());
    }
    int width = 0, height = 0;
    window.framebuffer_size(&width, &height);
    glm::mat4 view, proj;
    viewer.Render(width, height, camera, &view, &proj);
    stats->Frame();
    if (o.hud) DrawHud(&renderer, viewer, *stats, client->connected(), width, height);
    window.EndFrame(&camera);
  }
  return 0;
}

}  // namespace
}  // namespace posecast::view

int main(int argc, char** argv) {
  using namespace posecast;
  view::Options options;
  cli::CommandLine cl(
      "posecast-view",
      "The thin render client: fetches each rig's mesh by content hash, subscribes, and draws\n"
      "every entity skinned on the GPU (a window, or --headless through EGL).",
      cli::Usage{"posecast-view", view::kSynopsis, 2}, [&cl, &options] {
        if (options.headless && (options.frames == 0 || options.out.empty())) {
          return cl.Fail(cl.app(), "--headless needs --frames N and --out DIR");
        }
        client::Client client(view::MakeClientOptions(options, options.host, options.port));
        view::HudStats stats;
        client.on_frame = [&stats](const client::FrameInfo& info) {
          const double ms = info.latency_ns / 1e6;
          if (!std::isfinite(ms)) return;
          stats.latency_ms = stats.have_latency ? 0.95 * stats.latency_ms + 0.05 * ms : ms;
          stats.have_latency = true;
        };
        return options.headless ? view::RunHeadless(options, &client, &stats)
                                : view::RunWindow(options, &client, &stats);
      });
  view::AddFlags(cl.app(), &options);
  return cl.Run(argc, argv);
}
