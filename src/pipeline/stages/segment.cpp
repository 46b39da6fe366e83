// Stage "segment": the kept heart's atoms named as six compartments (segment.h), veins and the
// aorta's branches cut off; the model's blood pool as label maps and surfaces.
#include <fstream>

#include "heartmesh/enhancement.h"
#include "heartmesh/labels.h"
#include "heartmesh/offset.h"
#include "heartmesh/parallel.h"
#include "heartmesh/plausibility.h"
#include "heartmesh/segment.h"
#include "pipeline/files.h"
#include "pipeline/stage.h"
#include "pipeline/stages/blood_pool.h"
#include "render/view.h"

namespace heartmesh::pipeline {

namespace {

/// The curated blood pool (the compartments, by curation part) and what curation kept but no
/// compartment holds (veins' stubs included): per flow tetrahedron.
struct PoolTets {
  std::vector<int16_t> heart, cut;
};

PoolTets pool_tets(const Model& m) {
  const FlowComplex& fc = m.flow;
  PoolTets p{std::vector<int16_t>(fc.tets.size(), 0), std::vector<int16_t>(fc.tets.size(), 0)};
  for (size_t t = 0; t < fc.tets.size(); ++t) {
    if (!fc.tet_in(static_cast<int32_t>(t))) continue;
    const int8_t part = m.curation.part[static_cast<size_t>(fc.manifold[t])];
    if (part > 0 && m.tet_label[t] > 0) p.heart[t] = part;
    if (part > 0 && m.tet_label[t] == 0) p.cut[t] = 1;
  }
  return p;
}

void write_curated(Model& m, StageContext& c) {
  const PoolTets pool = pool_tets(m);
  write_blood_pool(m, c, pool.heart, pool.cut);
}

nlohmann::json segmentation_json(const Segmentation& seg) {
  nlohmann::json comps = nlohmann::json::object();
  for (int l = kLV; l <= kPA; ++l) {
    const auto& x = seg.compartments[static_cast<size_t>(l)];
    comps[std::string(label_name(l))] = {
        {"volume_ml", x.volume_ml}, {"area_mm2", x.area_mm2}, {"confidence", x.confidence}, {"atoms", x.pieces}};
  }
  return {{"compartments", comps},
          {"naming", seg.from_recipe ? "recipe" : "automatic"},
          {"cut_vessels_ml", seg.cut_vessels_ml},
          {"vein_stubs_ml", seg.vein_stubs_ml},
          {"artery_by_walls_ml", {{"AO", seg.artery_by_walls_ml[0]}, {"PA", seg.artery_by_walls_ml[1]}}},
          {"warnings", seg.warnings}};
}

/// The curation with every kept atom on the enhanced side `sides` (unchanged for both sides).
Curation on_sides(Curation cur, EnhancedSides sides) {
  if (sides == EnhancedSides::kBoth) return cur;
  const int8_t part = sides == EnhancedSides::kLeft ? kLeftPart : kRightPart;
  for (auto& p : cur.part)
    if (p != kDiscardedPart) p = part;
  (sides == EnhancedSides::kLeft ? cur.left_ml : cur.right_ml) = cur.kept_ml;
  (sides == EnhancedSides::kLeft ? cur.right_ml : cur.left_ml) = 0;
  return cur;
}

/// One reading of the kept heart: its sides, the compartments named on them, and the check.
struct Reading {
  EnhancedSides sides = EnhancedSides::kBoth;
  std::array<bool, 2> no_artery{false, false};  ///< SegmentParams::no_artery
  Curation curation;
  Segmentation segmentation;
  std::vector<int16_t> tet_label;
  LabelMap labels;
  Plausibility check;
};

Reading read_heart(const Model& m, const StageContext& c, const SegmentParams& sp, EnhancedSides sides,
                   std::optional<double> dim_level_hu = std::nullopt) {
  Reading r;
  r.sides = sides;
  r.no_artery = sp.no_artery;
  r.curation = on_sides(m.curation, sides);
  r.segmentation = segment(m.flow, r.curation, sp);
  r.tet_label = r.segmentation.label_of_tet(m.flow);
  r.labels = rasterize_tets(m.flow, c.input.grid, r.tet_label);
  r.check = check_plausibility(r.labels, sides, dim_level_hu);
  return r;
}

/// The widest lumen of the kept heart (the largest kept maximum's h, mm).
double widest_kept(const Model& m) {
  double h = 0;
  for (size_t x = 0; x < m.flow.maxima.size(); ++x)
    if (m.curation.part[x] != kDiscardedPart) h = std::max(h, m.flow.maxima[x].h);
  return h;
}

/// The heart read again without the great artery of each side whose artery does not rise above
/// its ventricle in `r` (a great artery leaves the base upwards, so what the three-seed reading
/// named the artery is a part of the ventricle or the atrium: the scan shows no artery on that
/// side). Kept when it passes every check; otherwise `r`.
Reading without_sunken_arteries(const Model& m, const StageContext& c, SegmentParams sp, Reading r) {
  bool any = false;
  for (const PlausibilityFinding& f : r.check.implausible)
    if (f.subject == kAO || f.subject == kPA) sp.no_artery[f.subject == kAO ? 0 : 1] = any = true;
  if (!any) return r;
  Reading without = read_heart(m, c, sp, r.sides);
  return without.check.implausible.empty() ? std::move(without) : std::move(r);
}

/// The heart read on both sides (again without a sunken artery where it has one:
/// without_sunken_arteries); where that model is partial or implausible and named
/// automatically, a side not enhanced beside it (find_dim_side, with lumen cores half as wide as
/// the heart's widest lumen, as a heart half's chambers are) makes it one side, kept when that
/// model passes every check. `dim` receives the search's record (null when none was made).
Reading read_automatically(const Model& m, const StageContext& c, const SegmentParams& sp, nlohmann::json& dim) {
  Reading both = without_sunken_arteries(m, c, sp, read_heart(m, c, sp, EnhancedSides::kBoth));
  dim = nullptr;
  if (!both.check.partial() && both.check.implausible.empty()) return both;
  // The lowest level taken as blood: the dim lumens' isovalue where the blood has two levels.
  const SurfaceParams& sp_surface = c.recipe.surface;
  if (!m.levels) return both;  // no histogram levels to tell dim blood by
  const DimSide d = find_dim_side(m.ct, both.labels, *m.levels, sp_surface.dim_isovalue.value_or(*sp_surface.isovalue),
                                  0.5 * widest_kept(m));
  dim = d.to_json();
  if (!d.found) return both;
  Reading one = read_heart(m, c, sp, d.enhanced, d.level_hu);
  // Why the one-sided reading was not kept, where it was not.
  dim["one_side_findings"] = nlohmann::json::array();
  for (const auto& f : one.check.implausible) dim["one_side_findings"].push_back(f.message);
  return one.check.implausible.empty() ? std::move(one) : std::move(both);
}

void run_segment(Model& m, StageContext& c) {
  SegmentParams sp;
  sp.assignments = c.recipe.segment.assignments;
  sp.whole_heart = c.recipe.segment.whole_heart;
  sp.ct = &m.ct;
  sp.isovalue = *c.recipe.surface.isovalue;
  nlohmann::json dim = nullptr;
  Reading r = c.recipe.segment.enhanced || sp.assignments
                  ? read_heart(m, c, sp, c.recipe.segment.enhanced.value_or(EnhancedSides::kBoth))
                  : read_automatically(m, c, sp, dim);
  c.recipe.segment.enhanced = r.sides;
  m.curation = std::move(r.curation);
  m.segmentation = std::move(r.segmentation);
  m.tet_label = std::move(r.tet_label);
  m.labels = std::move(r.labels);
  c.recipe.segment.assignments = m.segmentation.assignments;
  // The view reads the flow complex, which this stage frees: built now, beside the blood pool's
  // files (both only read the flow complex, the curation and the names), written beside the next.
  parallel_invoke([&] { write_curated(m, c); },
                  [&] { m.view = view::blood_view(m.flow, m.curation, m.segmentation, m.tet_label); });
  c.defer([&m, path = c.file(files::kView)] { write_json(m.view, path); });
  // Curation's record, completed with what the compartments leave out of the kept clusters.
  c.summary["curation"]["cut_vessels_ml"] = m.segmentation.cut_vessels_ml;
  c.summary["curation"]["left_ml"] = m.curation.left_ml;
  c.summary["curation"]["right_ml"] = m.curation.right_ml;
  write_json(c.summary["curation"], c.file(files::kClusters));
  write_compartments(m, c);
  c.summary["segmentation"] = segmentation_json(m.segmentation);
  // The sides read without a great artery (without_sunken_arteries): their artery is absent.
  c.summary["segmentation"]["read_without_artery"] = nlohmann::json::array();
  for (int s : {0, 1})
    if (r.no_artery[static_cast<size_t>(s)])
      c.summary["segmentation"]["read_without_artery"].push_back(s ? "PA" : "AO");
  c.summary["plausibility"] = r.check.to_json();
  if (!dim.is_null()) c.summary["plausibility"]["dim_side"] = dim;
}

}  // namespace

StageDef segment_stage() {
  StageDef s;
  s.name = "segment";
  s.sections = {"segmentation", "plausibility"};
  s.run = run_segment;
  s.load = [](Model& m, StageContext& c) {
    load_blood_pool(m, c);
    // The view of a run resumed later: as written (older output directories have none).
    std::ifstream is(c.file(files::kView));
    if (is) m.view = nlohmann::json::parse(is, nullptr, false);
    if (m.view.is_discarded() || (is && !m.view.is_object())) {
      c.note(std::string(files::kView) +
             " is not readable JSON: the report's 3-D view shows the compartments by label, "
             "without atoms to pick or curation's clusters (rerun from the start to remake it)");
      m.view = nullptr;
    }
  };
  // No later stage reads the flow complex or the smoothed CT: freed, the offset and mesh stages
  // run with the memory they had.
  s.release = [](Model& m) {
    m.flow = FlowComplex{};
    m.ct = Volume{};
    m.component_of = {};
  };
  s.kept = blood_pool_files();
  s.not_resumable = "segmentation reads the flow complex and the smoothed CT, which are kept in memory only";
  return s;
}

}  // namespace heartmesh::pipeline
