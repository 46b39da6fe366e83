#include <fstream>
#include <set>

#include "heartmesh/error.h"
#include "heartmesh/pipeline.h"

namespace heartmesh {
using nlohmann::json;

json Recipe::to_json() const {
  json j;
  j["smooth_mm"] = smooth_mm;
  j["isovalue"] = isovalue ? json(*isovalue) : json(nullptr);
  j["rho_clean"] = rho_clean ? json(*rho_clean) : json(nullptr);
  j["rho_split"] = rho_split ? json(*rho_split) : json(nullptr);
  j["keep_clusters"] = keep_clusters;
  j["totalsegmentator_labels"] = totalsegmentator_labels;
  j["assignments"] = assignments ? assignments_to_json(*assignments) : json(nullptr);
  return j;
}

Recipe Recipe::from_json(const json& j) {
  if (!j.is_object()) throw InvalidInput("recipe must be a JSON object");
  static const std::set<std::string> known = {"smooth_mm", "isovalue", "rho_clean", "rho_split", "keep_clusters",
                                                "totalsegmentator_labels", "assignments"};
  for (const auto& [k, v] : j.items())
    if (!known.count(k)) throw InvalidInput("unknown recipe key '" + k + "'");
  Recipe r;
  const auto num = [&](const char* k) -> std::optional<double> {
    if (!j.contains(k) || j[k].is_null()) return std::nullopt;
    if (!j[k].is_number()) throw InvalidInput(std::string("recipe key '") + k + "' must be a number or null");
    return j[k].get<double>();
  };
  if (auto x = num("smooth_mm")) r.smooth_mm = *x;
  r.isovalue = num("isovalue");
  r.rho_clean = num("rho_clean");
  r.rho_split = num("rho_split");
  if (auto x = num("keep_clusters")) {
    if (*x < 1 || *x != std::floor(*x)) throw InvalidInput("recipe key 'keep_clusters' must be a positive integer");
    r.keep_clusters = static_cast<int>(*x);
  }
  if (j.contains("totalsegmentator_labels")) {
    if (!j["totalsegmentator_labels"].is_boolean()) throw InvalidInput("recipe key 'totalsegmentator_labels' must be true or false");
    r.totalsegmentator_labels = j["totalsegmentator_labels"].get<bool>();
  }
  if (j.contains("assignments") && !j["assignments"].is_null()) r.assignments = assignments_from_json(j["assignments"]);
  return r;
}

Recipe Recipe::load(const std::filesystem::path& p) {
  std::ifstream is(p);
  if (!is) throw IoError("file not found: " + p.string());
  try {
    return from_json(json::parse(is));
  } catch (const json::parse_error& e) {
    throw InvalidInput("recipe " + p.string() + " is not valid JSON: " + std::string(e.what()));
  }
}

}  // namespace heartmesh
