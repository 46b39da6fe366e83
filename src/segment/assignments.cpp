// The recipe's segment.assignments (segment.h): every kept atom's compartment by its key, as
// JSON, apart from the segmentation so that the recipe's readers link without it.
#include "heartmesh/error.h"
#include "heartmesh/labels.h"
#include "heartmesh/segment.h"

namespace heartmesh {
namespace {

/// A compartment's name, or "none" (0): kept by curation but in no compartment (a vein cut off).
int16_t label_from_name(const std::string& s) {
  if (s == "none") return 0;
  for (int l = kLV; l <= kPA; ++l)
    if (label_name(l) == s) return static_cast<int16_t>(l);
  throw InvalidInput("unknown compartment '" + s + "' in the recipe (use LV, RV, LA, RA, AO, PA or none)");
}

}  // namespace

nlohmann::json assignments_to_json(const std::vector<PieceAssignment>& a) {
  nlohmann::json j = nlohmann::json::object();
  for (int l = kLV; l <= kPA; ++l) j[std::string(label_name(l))] = nlohmann::json::array();
  j["none"] = nlohmann::json::array();
  for (const auto& p : a)
    j[p.label ? std::string(label_name(p.label)) : std::string("none")].push_back({p.key.x, p.key.y, p.key.z});
  return j;
}

std::vector<PieceAssignment> assignments_from_json(const nlohmann::json& j) {
  if (!j.is_object())
    throw InvalidInput("recipe 'assignments' must be an object of compartment -> list of atom centres");
  std::vector<PieceAssignment> out;
  for (const auto& [name, list] : j.items()) {
    const int16_t l = label_from_name(name);
    if (!list.is_array()) throw InvalidInput("recipe assignments for " + name + " must be a list");
    for (const auto& k : list) {
      if (!k.is_array() || k.size() != 3 || !k[0].is_number() || !k[1].is_number() || !k[2].is_number())
        throw InvalidInput("recipe assignment entries must be [x, y, z] atom centres in mm");
      out.push_back({{k[0].get<double>(), k[1].get<double>(), k[2].get<double>()}, l});
    }
  }
  return out;
}

}  // namespace heartmesh
