#include <limits>

#include "core/json_section.h"
#include "heartmesh/curate.h"

namespace heartmesh {

nlohmann::json CurateParams::to_json() const {
  return {{"rho_clean", json_or_null(rho_clean)},
          {"rho_split", json_or_null(rho_split)},
          {"keep_clusters", keep_clusters ? nlohmann::json(*keep_clusters) : nlohmann::json()}};
}

CurateParams CurateParams::from_json(const nlohmann::json& j) {
  const JsonSection s(j, "curate", {"rho_clean", "rho_split", "keep_clusters"});
  CurateParams p;
  p.rho_clean = s.number("rho_clean");
  p.rho_split = s.number("rho_split");
  if (s.has("keep_clusters"))
    p.keep_clusters = s.integer("keep_clusters", 1, 1, std::numeric_limits<int>::max(), "a positive integer");
  return p;
}

}  // namespace heartmesh
