// Internal to the graph loader: typed reads of TOML nodes that report a problem with its place.
#pragma once

#include <toml++/toml.h>

#include <cmath>
#include <cstdio>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

namespace posecast::graph::internal {

class Problems {
 public:
  explicit Problems(std::string_view label) : label_(label) {}
  void Add(std::string_view where, std::string_view message) {
    list_.push_back(label_ + ": " + std::string(where) + ": " + std::string(message));
  }
  bool empty() const { return list_.empty(); }
  std::vector<std::string>& list() { return list_; }

 private:
  std::string label_;
  std::vector<std::string> list_;
};

inline std::string Join(std::string_view a, std::string_view b) {
  return a.empty() ? std::string(b) : std::string(a) + "." + std::string(b);
}
inline std::string Index(std::string_view a, size_t i) {
  return std::string(a) + "[" + std::to_string(i) + "]";
}

// Reports every key of `table` not in `allowed` (typos such as `exit_time` are caught).
inline void CheckKeys(const toml::table& table, std::initializer_list<std::string_view> allowed,
                      std::string_view where, Problems& problems) {
  for (auto&& [key, node] : table) {
    bool known = false;
    for (std::string_view a : allowed) known = known || key.str() == a;
    if (!known) problems.Add(Join(where, key.str()), "unknown key");
  }
}

inline std::string FormatNumber(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%g", v);
  return buffer;
}

inline std::optional<std::string> ReadString(const toml::table& t, std::string_view key,
                                             std::string_view where, Problems& problems,
                                             bool required) {
  const toml::node* node = t.get(key);
  if (node == nullptr) {
    if (required) problems.Add(Join(where, key), "missing (a string)");
    return std::nullopt;
  }
  if (const auto* s = node->as_string()) return s->get();
  problems.Add(Join(where, key), "must be a string");
  return std::nullopt;
}

inline std::optional<double> NodeNumber(const toml::node& node) {
  if (const auto* i = node.as_integer()) return static_cast<double>(i->get());
  if (const auto* f = node.as_floating_point()) return f->get();
  return std::nullopt;
}

// A finite number (integer or float) within [lo, hi].
inline std::optional<double> ReadNumber(const toml::table& t, std::string_view key,
                                        std::string_view where, Problems& problems, bool required,
                                        double lo, double hi) {
  const toml::node* node = t.get(key);
  if (node == nullptr) {
    if (required) problems.Add(Join(where, key), "missing (a number)");
    return std::nullopt;
  }
  std::optional<double> v = NodeNumber(*node);
  if (!v || !std::isfinite(*v)) {
    problems.Add(Join(where, key), "must be a finite number");
    return std::nullopt;
  }
  if (*v < lo || *v > hi) {
    problems.Add(Join(where, key), "out of range [" + FormatNumber(lo) + ", " + FormatNumber(hi) +
                                       "]: " + FormatNumber(*v));
    return std::nullopt;
  }
  return v;
}

}  // namespace posecast::graph::internal
