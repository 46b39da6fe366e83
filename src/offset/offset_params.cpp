#include <set>

#include "core/json_section.h"
#include "heartmesh/error.h"
#include "heartmesh/labels.h"
#include "heartmesh/offset.h"

namespace heartmesh {

nlohmann::json OffsetParams::to_json() const {
  nlohmann::json th = nlohmann::json::object();
  for (int l = kLV; l <= kPA; ++l) th[std::string(label_name(l))] = thickness_mm[static_cast<size_t>(l)];
  return {{"thickness_mm", th},     {"iso", iso},
          {"band_mm", band_mm},     {"smoothstep", smoothstep},
          {"grid_size", grid_size}, {"spacing_mm", spacing_mm}};
}

OffsetParams OffsetParams::from_json(const nlohmann::json& j) {
  const JsonSection s(j, "offset", {"thickness_mm", "iso", "band_mm", "smoothstep", "grid_size", "spacing_mm"});
  OffsetParams p;
  if (j.contains("thickness_mm")) {
    std::set<std::string> names;
    for (int l = kLV; l <= kPA; ++l) names.insert(std::string(label_name(l)));
    const JsonSection t(s["thickness_mm"], "offset.thickness_mm", names);
    for (int l = kLV; l <= kPA; ++l) t.read(std::string(label_name(l)), p.thickness_mm[static_cast<size_t>(l)]);
  }
  s.read("iso", p.iso);
  s.read("band_mm", p.band_mm);
  p.smoothstep = s.boolean("smoothstep", false);
  if (auto x = s.number("grid_size")) p.grid_size = static_cast<int>(*x);
  s.read("spacing_mm", p.spacing_mm);
  return p;
}

void check_params(const OffsetParams& p) {
  if (!(p.iso > 0)) throw InvalidParameter("offset isovalue must be > 0");
  for (int l = 1; l <= 6; ++l)
    if (!(p.thickness_mm[static_cast<size_t>(l)] > 0))
      throw InvalidParameter(std::string("wall thickness of ") + std::string(label_name(l)) +
                             " must be > 0 mm (weight > 0)");
  if (!(p.band_mm >= 0)) throw InvalidParameter("smoothing band must be >= 0 mm");
}

}  // namespace heartmesh
