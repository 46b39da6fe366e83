// Stage "curate": clusters of stable manifolds by the merge rule; the heart kept, the clutter
// discarded, the heart split into its left and right parts (curate.h).
#include <algorithm>

#include "heartmesh/curate.h"
#include "heartmesh/error.h"
#include "pipeline/files.h"
#include "pipeline/stage.h"
#include "pipeline/stages/curation_summary.h"
#include "pipeline/stages/flow_build.h"

namespace heartmesh::pipeline {

namespace {

/// At most this many clusters and untriangulated components are listed in the summary.
constexpr size_t kListedClusters = 50, kListedComponents = 20;

/// Curation of the chosen components; when they cannot be curated (no blood pool, no left /
/// right split: the most voluminous component was not the heart's), of every component.
Curation curate_chosen(Model& m, const CurateParams& p, nlohmann::json& summary) {
  try {
    return curate(m.flow, p);
  } catch (const EmptyResult&) {
    if (std::all_of(m.chosen.begin(), m.chosen.end(), [](char c) { return c != 0; })) throw;
    std::fill(m.chosen.begin(), m.chosen.end(), 1);
    build_chosen_flow(m, summary);
    return curate(m.flow, p);
  }
}

/// Curates, triangulating more components while one left out could hold a cluster as large as
/// a kept one.
void curate_widening(Model& m, const CurateParams& p, nlohmann::json& summary) {
  m.curation = curate_chosen(m, p, summary);
  const auto smallest_kept = [&] {
    const auto& clusters = m.curation.clean.clusters;
    const size_t k = std::min<size_t>(static_cast<size_t>(std::max(1, p.keep_clusters)), clusters.size());
    return k > 0 ? clusters[k - 1].volume : 0.0;
  };
  while (widen_components(m.components, smallest_kept(), m.chosen)) {
    build_chosen_flow(m, summary);
    m.curation = curate_chosen(m, p, summary);
  }
}

/// The discarded in-manifolds' boundary and, as they are, the components never triangulated.
SurfaceMesh discarded_with_untriangulated(const Model& m) {
  SurfaceMesh d = discarded_surface(m.flow, m.curation.part);
  const SurfaceMesh untouched = chosen_triangles(m, false);
  const auto base = static_cast<int32_t>(d.vertices.size());
  d.vertices.insert(d.vertices.end(), untouched.vertices.begin(), untouched.vertices.end());
  d.normals.insert(d.normals.end(), untouched.normals.begin(), untouched.normals.end());
  for (const auto& t : untouched.triangles) d.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
  d.labels.resize(d.triangles.size(), 0);
  return d;
}

nlohmann::json curation_json(const Model& m) {
  const Curation& cur = m.curation;
  nlohmann::json clusters = nlohmann::json::array();
  for (const auto& c : cur.clean.clusters) {
    if (clusters.size() >= kListedClusters) break;
    clusters.push_back({{"volume_ml", c.volume / 1000.0},
                        {"hmax_mm", c.hmax},
                        {"tetrahedra", c.tet_count},
                        {"centroid_mm", {c.centroid.x, c.centroid.y, c.centroid.z}},
                        {"maxima", c.members.size()}});
  }
  nlohmann::json skipped = nlohmann::json::array();
  std::vector<size_t> order;
  for (size_t k = 0; k < m.components.size(); ++k)
    if (!m.chosen[k] && m.components[k].volume_mm3 > 0) order.push_back(k);
  std::sort(order.begin(), order.end(),
            [&](size_t a, size_t b) { return m.components[a].volume_mm3 > m.components[b].volume_mm3; });
  for (size_t k : order) {
    if (skipped.size() >= kListedComponents) break;
    skipped.push_back({{"volume_ml", m.components[k].volume_mm3 / 1000.0}, {"triangles", m.components[k].triangles}});
  }
  return {{"rho_clean", cur.rho_clean},
          {"rho_split", cur.rho_split},
          {"kept_ml", cur.kept_ml},
          {"left_ml", cur.left_ml},
          {"right_ml", cur.right_ml},
          {"discarded_ml", cur.discarded_ml},
          {"clusters", clusters},
          {kCleanSweepKey, sweep_json(cur.clean_sweep)},
          {kSplitSweepKey, sweep_json(cur.split_sweep)},
          {"untriangulated_components", skipped}};
}

void run_curate(Model& m, StageContext& c) {
  curate_widening(m, c.recipe.curate, c.summary);
  c.recipe.curate.rho_clean = m.curation.rho_clean;
  c.recipe.curate.rho_split = m.curation.rho_split;
  c.summary["curation"] = curation_json(m);
  // The surface of the clutter (bones, often most of the isosurface) is built and written beside
  // the segmentation; no later stage modifies what it reads.
  c.defer([&m, path = c.file(files::kDiscarded)] {
    m.discarded = discarded_with_untriangulated(m);
    write_surface(m.discarded, path);
  });
}

}  // namespace

nlohmann::json sweep_json(const std::vector<RhoSample>& sweep) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& s : sweep) a.push_back({s.rho, s.clusters, s.largest_ml, s.second_ml});
  return a;
}

std::vector<RhoSample> clean_sweep_from_summary(const nlohmann::json& summary) {
  std::vector<RhoSample> out;
  if (!summary.contains("curation") || !summary["curation"].contains(kCleanSweepKey)) return out;
  for (const auto& r : summary["curation"][kCleanSweepKey])
    out.push_back({r[0].get<double>(), r[1].get<int64_t>(), r[2].get<double>(), r[3].get<double>()});
  return out;
}

StageDef curate_stage() {
  StageDef s;
  s.name = "curate";
  s.sections = {"curation"};
  s.run = run_curate;
  s.load = [](Model& m, StageContext& c) { m.discarded = read_surface(c.file(files::kDiscarded)); };
  s.kept = {files::kDiscarded};
  s.not_resumable = "curation reads the flow complex, which is kept in memory only";
  return s;
}

}  // namespace heartmesh::pipeline
