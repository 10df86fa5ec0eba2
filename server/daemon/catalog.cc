#include "server/daemon/catalog.h"

#include <algorithm>

namespace posecast::daemon {

const CatalogEntity* Catalog::FindEntity(uint32_t id) const {
  const auto it = std::lower_bound(entities.begin(), entities.end(), id,
                                   [](const CatalogEntity& e, uint32_t v) { return e.id < v; });
  return it == entities.end() || it->id != id ? nullptr : &*it;
}

const LoadedRig* Catalog::FindRig(std::string_view name) const {
  for (const auto& r : rigs) {
    if (r->name == name) return r.get();
  }
  return nullptr;
}

const LoadedRig* Catalog::FindRigByHash(const protocol::ContentHash& hash) const {
  for (const auto& r : rigs) {
    if (r->hash == hash) return r.get();
  }
  return nullptr;
}

const GraphEntry* Catalog::FindGraph(std::string_view name) const {
  for (const GraphEntry& g : graphs) {
    if (g.name == name) return &g;
  }
  return nullptr;
}

}  // namespace posecast::daemon
