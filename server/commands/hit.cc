// `posecast hit HOST:PORT --tick T --ray ox,oy,oz,dx,dy,dz [--max-distance D]
// [--entities a,b,...] [--token T]`: the nearest hit of a ray (world coordinates, as `pose`
// reports them) against the entities' hit capsules posed at tick T, as one JSON object:
// {"hit":true,"tick":T,"entity":ID,"joint":NAME,"distance":D,"point":[x,y,z]} or
// {"hit":false,"tick":T}.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "server/commands/commands.h"
#include "server/commands/control.h"
#include "server/commands/json_text.h"

namespace posecast::cli {
namespace {

struct HitArgs {
  client::ClientOptions address;
  uint32_t tick = protocol::kNewestTick;
  std::vector<float> ray;
  float max_distance = 1000.0f;
  std::vector<std::string> entities;
  std::string token;
  bool has_token = false;
};

const client::EntityState* FindByNameOrId(client::Client& c, const std::string& name) {
  const client::EntityState* e = c.FindEntityByName(name);
  if (e != nullptr) return e;
  char* end = nullptr;
  const unsigned long id = std::strtoul(name.c_str(), &end, 10);
  if (end != name.c_str() && *end == '\0') return c.FindEntity(static_cast<uint32_t>(id));
  return nullptr;
}

int RunHit(const HitArgs& a) {
  const float dx = a.ray[3], dy = a.ray[4], dz = a.ray[5];
  bool finite = true;
  for (float v : a.ray) finite = finite && std::isfinite(v);
  if (!finite || !(dx * dx + dy * dy + dz * dz > 1e-12f)) {
    std::fprintf(stderr,
                 "posecast hit: --ray needs a finite origin and a direction that is not zero\n");
    return 2;
  }
  client::ClientOptions options;
  options.host = a.address.host;
  options.port = a.address.port;
  options.role = a.has_token ? protocol::Role::kController : protocol::Role::kViewer;
  options.token = a.token;
  options.subscribe = false;
  options.reconnect = false;
  options.client_name = "posecast-hit";
  client::Client client(options);
  std::string error;
  if (!client.Connect(&error)) {
    std::fprintf(stderr, "posecast hit: refused: %s\n", error.c_str());
    return 1;
  }
  protocol::HitQuery q;
  q.tick = a.tick;
  for (int i = 0; i < 3; ++i) {
    q.origin[static_cast<size_t>(i)] = a.ray[static_cast<size_t>(i)];
    q.direction[static_cast<size_t>(i)] = a.ray[static_cast<size_t>(i + 3)];
  }
  q.max_distance = a.max_distance;
  for (const std::string& name : a.entities) {
    const client::EntityState* e = FindByNameOrId(client, name);
    if (e == nullptr) {
      std::fprintf(stderr, "posecast hit: refused: no entity '%s' on the daemon\n", name.c_str());
      return 1;
    }
    q.entity_ids.push_back(e->id);
  }
  protocol::HitAnswer answer;
  if (!client.QueryHit(q, &answer, &error)) {
    std::fprintf(stderr, "posecast hit: refused: %s\n", error.c_str());
    return 1;
  }
  std::string out = "{\"hit\":" + std::string(answer.hit ? "true" : "false") +
                    ",\"tick\":" + std::to_string(answer.tick);
  if (answer.hit) {
    const client::EntityState* e = client.FindEntity(answer.entity_id);
    if (e == nullptr || e->rig_state == nullptr ||
        answer.joint >= e->rig_state->joint_names.size()) {
      std::fprintf(stderr, "posecast hit: the daemon answered entity %u joint %u, not listed\n",
                   answer.entity_id, static_cast<unsigned>(answer.joint));
      return 1;
    }
    out += ",\"entity\":" + JsonString(e->name) +
           ",\"joint\":" + JsonString(e->rig_state->joint_names[answer.joint]) +
           ",\"distance\":" + JsonFloat(answer.distance) + ",\"point\":[" +
           JsonFloat(answer.point[0]) + "," + JsonFloat(answer.point[1]) + "," +
           JsonFloat(answer.point[2]) + "]";
  }
  out += "}\n";
  std::fputs(out.c_str(), stdout);
  return 0;
}

}  // namespace

void AddHit(CommandLine& cl, CLI::App& parent) {
  auto a = std::make_shared<HitArgs>();
  CLI::App& cmd = cl.Add(
      parent, "hit", "casts a ray against the entities' hit capsules at a past tick",
      Usage{"posecast hit",
            "usage: posecast hit HOST:PORT --tick T --ray ox,oy,oz,dx,dy,dz [--max-distance D] "
            "[--entities a,b,...] [--token T]"},
      [a] { return RunHit(*a); });
  AddValue<client::ClientOptions>(
      cmd, "ADDRESS", &a->address,
      [](const std::string& text, client::ClientOptions* c) {
        return client::ParseAddress(text, &c->host, &c->port);
      },
      "HOST:PORT", "posecastd's address (HOST:PORT)")
      ->required()
      ->type_name("");
  cmd.add_option("--tick", a->tick, "the tick to query (default: the newest held)")->type_name("T");
  cmd.add_option("--ray", a->ray, "origin and direction in world coordinates (metres)")
      ->delimiter(',')
      ->expected(6)
      ->required()
      ->type_name("ox,oy,oz,dx,dy,dz");
  cmd.add_option("--max-distance", a->max_distance, "how far along the ray (default 1000 m)")
      ->check(CLI::Range(1e-6f, 1e9f))
      ->type_name("D");
  cmd.add_option("--entities", a->entities, "only these entities, comma-separated")
      ->delimiter(',')
      ->type_name("a,b,...");
  cmd.add_option_function<std::string>(
         "--token",
         [a](const std::string& token) {
           a->token = token;
           a->has_token = true;
         },
         "controller token (not needed: any client may ask)")
      ->type_name("T");
}

}  // namespace posecast::cli
