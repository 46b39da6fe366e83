// The recipe: one section per stage, each read and written by its parameter struct.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>

#include "core/json_section.h"
#include "heartmesh/error.h"
#include "heartmesh/labels.h"
#include "heartmesh/pipeline.h"

namespace heartmesh {
using nlohmann::json;

json SegmentStageParams::to_json() const {
  return {{"totalsegmentator_labels", totalsegmentator_labels},
          {"whole_heart", whole_heart},
          {"enhanced", enhanced ? json(to_string(*enhanced)) : json(nullptr)},
          {"assignments", assignments ? assignments_to_json(*assignments) : json(nullptr)}};
}

SegmentStageParams SegmentStageParams::from_json(const json& j) {
  const JsonSection s(j, "segment", {"totalsegmentator_labels", "whole_heart", "enhanced", "assignments"});
  SegmentStageParams p;
  p.totalsegmentator_labels = s.boolean("totalsegmentator_labels", false);
  p.whole_heart = s.boolean("whole_heart", false);
  if (s.has("enhanced")) {
    if (!s["enhanced"].is_string())
      throw InvalidInput("recipe key 'segment.enhanced' must be \"both\", \"left\", \"right\" or null");
    p.enhanced = enhanced_sides_from_string(s["enhanced"].get<std::string>());
  }
  if (s.has("assignments")) p.assignments = assignments_from_json(s["assignments"]);
  return p;
}

StuffParams MeshStageParams::stuff() const {
  StuffParams p;
  p.spacing_mm = lattice_mm;
  p.alpha_long = alpha_long;
  p.alpha_short = alpha_short;
  p.graded = graded;
  p.grading_levels = grading_levels;
  return p;
}

json MeshStageParams::to_json() const {
  return {{"lattice_mm", lattice_mm},
          {"alpha_long", alpha_long},
          {"alpha_short", alpha_short},
          {"blood_mesh", blood_mesh},
          {"graded", graded},
          {"grading_levels", grading_levels},
          {"combined_mesh", combined_mesh},
          {"blood_mesh_complete", blood_mesh_complete},
          {"order", order},
          {"hex", hex}};
}

MeshStageParams MeshStageParams::from_json(const json& j) {
  const JsonSection s(j, "mesh",
                      {"lattice_mm", "alpha_long", "alpha_short", "blood_mesh", "graded", "grading_levels",
                       "combined_mesh", "blood_mesh_complete", "order", "hex"});
  MeshStageParams p;
  s.read("lattice_mm", p.lattice_mm);
  s.read("alpha_long", p.alpha_long);
  s.read("alpha_short", p.alpha_short);
  p.blood_mesh = s.boolean("blood_mesh", true);
  p.graded = s.boolean("graded", true);
  p.combined_mesh = s.boolean("combined_mesh", false);
  p.blood_mesh_complete = s.boolean("blood_mesh_complete", false);
  p.grading_levels = s.integer("grading_levels", p.grading_levels, 1, 6, "an integer in [1, 6]");
  p.order = s.integer("order", 1, 1, 2, "1 or 2");
  p.hex = s.boolean("hex", false);
  return p;
}

json FibreStageParams::to_json() const {
  const FibreAngles& a = rules.angles;
  return {{"ventricles", ventricles},     {"alpha_endo_deg", a.alpha_endo},
          {"alpha_epi_deg", a.alpha_epi}, {"beta_endo_deg", a.beta_endo},
          {"beta_epi_deg", a.beta_epi},   {"apicobasal", rules.long_axis ? "long_axis" : "gradient"}};
}

FibreStageParams FibreStageParams::from_json(const json& j) {
  const JsonSection s(j, "fibres",
                      {"ventricles", "alpha_endo_deg", "alpha_epi_deg", "beta_endo_deg", "beta_epi_deg", "apicobasal"});
  FibreStageParams p;
  p.ventricles = s.boolean("ventricles", true);
  FibreAngles& a = p.rules.angles;
  for (auto [key, x] : {std::pair{"alpha_endo_deg", &a.alpha_endo}, std::pair{"alpha_epi_deg", &a.alpha_epi},
                        std::pair{"beta_endo_deg", &a.beta_endo}, std::pair{"beta_epi_deg", &a.beta_epi}}) {
    s.read(key, *x);
    if (std::abs(*x) > 90)
      throw InvalidInput("recipe key 'fibres." + std::string(key) + "' must be in [-90, 90] degrees");
  }
  if (s.has("apicobasal")) {
    const json& v = s["apicobasal"];
    if (!v.is_string() || (v != "long_axis" && v != "gradient"))
      throw InvalidInput("recipe key 'fibres.apicobasal' must be \"long_axis\" or \"gradient\"");
    p.rules.long_axis = v == "long_axis";
  }
  return p;
}

bool OutputParams::has(const std::string& format) const {
  return std::find(formats.begin(), formats.end(), format) != formats.end();
}

std::vector<std::string> OutputParams::parse(const std::string& list) {
  std::vector<char> chosen(kFormats.size(), 0);
  chosen[0] = 1;  // vtu
  size_t from = 0;
  while (from <= list.size()) {
    size_t to = list.find(',', from);
    if (to == std::string::npos) to = list.size();
    std::string f = list.substr(from, to - from);
    f.erase(0, f.find_first_not_of(" \t"));
    f.erase(f.find_last_not_of(" \t") + 1);
    from = to + 1;
    if (f.empty()) continue;
    if (f == "all") {
      std::fill(chosen.begin(), chosen.end(), 1);
      continue;
    }
    if (f == "default") {
      for (const std::string& d : OutputParams().formats)
        chosen[static_cast<size_t>(std::find(kFormats.begin(), kFormats.end(), d) - kFormats.begin())] = 1;
      continue;
    }
    const auto it = std::find(kFormats.begin(), kFormats.end(), f);
    if (it == kFormats.end()) {
      std::string why = "unknown output format '" + f + "' (formats: ";
      for (const char* k : kFormats) {
        why += k;
        why += ", ";
      }
      why += "all, default)";
      throw InvalidParameter(why);
    }
    chosen[static_cast<size_t>(it - kFormats.begin())] = 1;
  }
  std::vector<std::string> out;
  for (size_t i = 0; i < kFormats.size(); ++i)
    if (chosen[i]) out.emplace_back(kFormats[i]);
  return out;
}

json OutputParams::to_json() const { return {{"formats", formats}}; }

OutputParams OutputParams::from_json(const json& j) {
  const JsonSection s(j, "output", {"formats"});
  OutputParams p;
  if (!s.has("formats")) return p;
  const json& f = s["formats"];
  std::string list;
  bool strings = f.is_array();
  for (const json& x : f.is_array() ? f : json::array()) {
    strings = strings && x.is_string();
    if (strings) list += x.get<std::string>() + ",";
  }
  if (!strings) throw InvalidInput("recipe key 'output.formats' must be a list of format names");
  try {
    p.formats = parse(list);
  } catch (const InvalidParameter& e) {
    throw InvalidInput(std::string("recipe key 'output.formats': ") + e.what());
  }
  return p;
}

json Recipe::to_json() const {
  return {{"surface", surface.to_json()},   {"curate", curate.to_json()}, {"segment", segment.to_json()},
          {"offset", offset.to_json()},     {"mesh", mesh.to_json()},     {"fibres", fibres.to_json()},
          {"surfaces", surfaces.to_json()}, {"output", output.to_json()}};
}

Recipe Recipe::from_json(const json& j) {
  const JsonSection s(j, "", {"surface", "curate", "segment", "offset", "mesh", "fibres", "surfaces", "output"});
  Recipe r;
  if (j.contains("surface")) r.surface = SurfaceParams::from_json(j["surface"]);
  if (j.contains("curate")) r.curate = CurateParams::from_json(j["curate"]);
  if (j.contains("segment")) r.segment = SegmentStageParams::from_json(j["segment"]);
  if (j.contains("offset")) r.offset = OffsetParams::from_json(j["offset"]);
  if (j.contains("mesh")) r.mesh = MeshStageParams::from_json(j["mesh"]);
  if (j.contains("fibres")) r.fibres = FibreStageParams::from_json(j["fibres"]);
  if (j.contains("surfaces")) r.surfaces = SmoothSurfaceParams::from_json(j["surfaces"]);
  if (j.contains("output")) r.output = OutputParams::from_json(j["output"]);
  return r;
}

void Recipe::validate() const {
  const auto num = [](double x) {
    char b[32];
    std::snprintf(b, sizeof b, "%g", x);
    return std::string(b);
  };
  // Finer than 0.1 mm, a heart's meshes would outgrow any machine (the real CT's ventricles
  // have 2.7 M tetrahedra at 1 mm); coarser than 20 mm, a cell is wider than a ventricle.
  if (!(mesh.lattice_mm >= 0.1 && mesh.lattice_mm <= 20))
    throw InvalidParameter("recipe key 'mesh.lattice_mm' is " + num(mesh.lattice_mm) +
                           ": the lattice spacing must lie in 0.1-20 mm");
  check_params(mesh.stuff());
  check_params(offset);
  // The thickest walls of a heart are a hypertrophic LV's, about 30 mm.
  for (int l = kLV; l <= kPA; ++l)
    if (offset.thickness_mm[static_cast<size_t>(l)] > 50)
      throw InvalidParameter(std::string("wall thickness of ") + std::string(label_name(l)) + " is " +
                             num(offset.thickness_mm[static_cast<size_t>(l)]) +
                             " mm: a heart's walls are at most about 30 mm");
}

Recipe Recipe::load(const std::filesystem::path& p) {
  std::ifstream is(p);
  if (!is) throw IoError("file not found: " + p.string());
  try {
    return from_json(json::parse(is));
  } catch (const json::parse_error& e) {
    throw InvalidInput("recipe " + p.string() + " is not valid JSON: " + std::string(e.what()));
  } catch (const json::exception& e) {  // a number too large for its type, found by the fuzzer
    throw InvalidInput("recipe " + p.string() + " holds a value that cannot be read: " + std::string(e.what()));
  }
}

}  // namespace heartmesh
