#include <cmath>

#include "server/daemon/vmc_toml.h"
#include "server/vmc/humanoid.h"
#include "server/vmc/source_filter.h"

namespace posecast::daemon {
namespace {

std::string Line(const toml::node& node) {
  const auto& source = node.source();
  return source.begin.line > 0 ? "line " + std::to_string(source.begin.line) + ": " : "";
}

// "HOST:PORT", or a bare port on 127.0.0.1 (VMC has no authentication: loopback by default).
bool Endpoint(const std::string& text, HostPort* out) {
  if (!text.empty() && text.find(':') == std::string::npos)
    return ParseHostPort("127.0.0.1:" + text, out);
  return ParseHostPort(text, out);
}

// A mask entry: a HumanBodyBones name, optionally followed by "/*".
bool MaskEntry(const std::string& entry) {
  std::string_view name = entry;
  if (name.ends_with("/*")) name.remove_suffix(2);
  return vmc::FindHumanBone(name) >= 0;
}

}  // namespace

void ParseEntityVmc(const toml::node& node, const std::string& place, const ProblemFn& problem,
                    VmcEntityConfig& out) {
  const toml::table* table = node.as_table();
  out.where = Line(node) + place;
  if (table == nullptr) {
    problem(out.where, "expected a table such as { out = \"127.0.0.1:39539\" }");
    return;
  }
  auto fail = [&](const toml::node& at, const std::string& key, std::string_view message) {
    problem(Line(at) + place + "." + key, message);
  };
  auto string_of = [&](const toml::node& at, const std::string& key, std::string* s) {
    if (const auto* v = at.as_string()) {
      *s = v->get();
      return true;
    }
    fail(at, key, "expected a string");
    return false;
  };
  auto duration = [&](const toml::node& at, const std::string& key, int64_t* ns) {
    std::string text;
    if (!string_of(at, key, &text)) return;
    if (!ParseDuration(text, ns)) fail(at, key, "expected a duration such as \"2s\" or \"500ms\"");
  };
  auto names = [&](const toml::node& at, const std::string& key, std::vector<std::string>* v) {
    const auto* array = at.as_array();
    if (array == nullptr) {
      fail(at, key, "expected an array of strings");
      return false;
    }
    for (size_t i = 0; i < array->size(); ++i) {
      std::string s;
      if (string_of(*array->get(i), key + "[" + std::to_string(i) + "]", &s)) v->push_back(s);
    }
    return true;
  };
  auto pairs = [&](const toml::node& at, const std::string& key,
                   std::vector<std::pair<std::string, std::string>>* v) {
    const auto* t = at.as_table();
    if (t == nullptr) {
      fail(at, key, "expected a table of names (Name = \"joint\")");
      return;
    }
    for (auto&& [name, value] : *t) {
      std::string s;
      if (string_of(value, key + "." + std::string(name.str()), &s)) {
        v->emplace_back(std::string(name.str()), s);
      }
    }
  };
  for (auto&& [key_node, value] : *table) {
    const std::string key(key_node.str());
    if (key == "in" || key == "out") {
      std::string text;
      if (!string_of(value, key, &text)) continue;
      HostPort hp;
      if (!Endpoint(text, &hp)) {
        fail(value, key, "expected HOST:PORT (or a port, on 127.0.0.1)");
      } else if (hp.port == 0 && key == "out") {
        fail(value, key, "needs a port (where the avatar app listens, usually 39539)");
      } else {
        (key == "in" ? out.in : out.out) = hp;
      }
    } else if (key == "sources") {
      std::vector<std::string> list;
      names(value, key, &list);
      for (const std::string& s : list) {
        vmc::SourceAddress a;
        if (!vmc::SourceAddress::Parse(s, &a)) {
          fail(value, key, "'" + s + "' is not an IP address");
        } else {
          out.sources.push_back(s);
        }
      }
    } else if (key == "weight") {
      double w = -1;
      if (const auto* f = value.as_floating_point())
        w = f->get();
      else if (const auto* i = value.as_integer())
        w = static_cast<double>(i->get());
      if (!(w >= 0.0 && w <= 1.0))
        fail(value, key, "expected a number in [0, 1]");
      else
        out.weight = static_cast<float>(w);
    } else if (key == "mask") {
      std::vector<std::string> list;
      names(value, key, &list);
      for (const std::string& m : list) {
        if (!MaskEntry(m)) {
          fail(value, key, "'" + m + "' is not a HumanBodyBones name (or Name/*)");
        } else {
          out.mask.push_back(m);
        }
      }
    } else if (key == "hold") {
      duration(value, key, &out.hold_ns);
    } else if (key == "fade") {
      duration(value, key, &out.fade_ns);
    } else if (key == "bones") {
      pairs(value, key, &out.bones);
      for (const auto& [bone, joint] : out.bones) {
        if (vmc::FindHumanBone(bone) < 0) {
          fail(value, key + "." + bone,
               "not a HumanBodyBones name (Hips, Spine, LeftUpperArm, ...)");
        }
      }
    } else if (key == "blendshapes") {
      pairs(value, key, &out.blendshapes);
    } else {
      fail(value, key,
           "unknown key (in, out, sources, weight, mask, hold, fade, bones, blendshapes)");
    }
  }
  if (out.empty()) problem(out.where, "needs `in` or `out`");
}

}  // namespace posecast::daemon
