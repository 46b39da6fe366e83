// Stage "curate": clusters of stable manifolds by the merge rule; the heart kept, the clutter
// discarded, the heart split into its left and right parts (curate.h).
#include <algorithm>
#include <limits>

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

/// A bone's cortical shell (1000-1900 HU) is far brighter than contrast blood (250-650 HU): a pool
/// whose brightest voxels exceed the heart's by half is bone.
constexpr double kBrighterThanBlood = 1.5;

/// The 95th percentile of a sample of CT values.
double percentile95(std::vector<float> v) {
  if (v.empty()) return 0;
  const auto k = v.begin() + static_cast<std::ptrdiff_t>(0.95 * double(v.size() - 1));
  std::nth_element(v.begin(), k, v.end());
  return *k;
}

/// The smoothed CT's 95th percentile just inside a surface component (its vertices moved one
/// voxel against their normals): in a blood pool, contrast blood; in a bone, its cortical shell.
double inside_rim_hu(const Model& m, int32_t component) {
  const Grid& g = m.ct.grid;
  const double step = std::max({g.spacing.x, g.spacing.y, g.spacing.z});
  std::vector<char> seen(m.initial.vertices.size(), 0);
  std::vector<float> v;
  for (size_t t = 0; t < m.initial.triangles.size(); ++t) {
    if (m.component_of[t] != component) continue;
    for (int32_t q : m.initial.triangles[t]) {
      if (seen[static_cast<size_t>(q)]) continue;
      seen[static_cast<size_t>(q)] = 1;
      const size_t i = static_cast<size_t>(q);
      v.push_back(m.ct.at_point(m.initial.vertices[i] - m.initial.normals[i] * step));
    }
  }
  return percentile95(std::move(v));
}

/// Adds the components that could be a separate pool of the heart (curate.h,
/// kSeparatePoolShare): at least a quarter of the kept cluster, and blood rather than bone. A
/// bone's cortical shell (1000-1900 HU) makes the CT just inside its surface far brighter than
/// contrast blood (250-650 HU) just inside the heart's. Returns whether `chosen` grew.
bool add_separate_pools(Model& m, double blood_hu) {
  const auto& clusters = m.curation.clean.clusters;
  if (clusters.empty()) return false;
  const double least = kSeparatePoolShare / (1 - kSeparatePoolShare) * clusters[0].volume / 1.05;
  int32_t heart = -1;  // the component holding the kept cluster: the most voluminous chosen one
  for (size_t k = 0; k < m.components.size(); ++k)
    if (m.chosen[k] && (heart < 0 || m.components[k].volume_mm3 > m.components[static_cast<size_t>(heart)].volume_mm3))
      heart = static_cast<int32_t>(k);
  if (heart < 0) return false;
  bool grew = false;
  for (size_t k = 0; k < m.components.size(); ++k)
    if (!m.chosen[k] && m.components[k].volume_mm3 >= least &&
        inside_rim_hu(m, static_cast<int32_t>(k)) <= kBrighterThanBlood * blood_hu) {
      m.chosen[k] = 1;
      grew = true;
    }
  return grew;
}

/// The smoothed CT's 95th percentile at the centroids of a cluster's tetrahedra.
double cluster_hu(const Model& m, const std::vector<int32_t>& members) {
  std::vector<char> in(m.flow.maxima.size(), 0);
  for (int32_t x : members) in[static_cast<size_t>(x)] = 1;
  std::vector<float> v;
  for (size_t t = 0; t < m.flow.tets.size(); ++t) {
    const int32_t x = m.flow.manifold[t];
    if (x < 0 || !in[static_cast<size_t>(x)]) continue;
    Vec3 c{};
    for (int32_t q : m.flow.tets[t]) c += m.flow.points[static_cast<size_t>(q)];
    v.push_back(m.ct.at_point(c / 4.0));
  }
  return percentile95(std::move(v));
}

/// A great vessel kept beyond rho_clean must be blood, not bone (a vertebral body against the
/// descending aorta): its CT at most kBrighterThanBlood times the blood level, as for a pool.
ClusterFilter blood_not_bone(const Model& m, double blood_hu) {
  return [&m, blood_hu](const std::vector<int32_t>& members) {
    return cluster_hu(m, members) <= kBrighterThanBlood * blood_hu;
  };
}

/// Curation of the chosen components; when they cannot be curated (no blood pool, no left /
/// right split: the most voluminous component was not the heart's), of every component.
Curation curate_chosen(Model& m, const CurateParams& p, double blood_hu, nlohmann::json& summary) {
  try {
    return curate(m.flow, p, {}, blood_not_bone(m, blood_hu));
  } catch (const EmptyResult&) {
    if (std::all_of(m.chosen.begin(), m.chosen.end(), [](char c) { return c != 0; })) throw;
    std::fill(m.chosen.begin(), m.chosen.end(), 1);
    build_chosen_flow(m, summary);
    return curate(m.flow, p, {}, blood_not_bone(m, blood_hu));
  }
}

/// The heart's pools must be blood, not bone (as in add_separate_pools: a bone's cortex is far
/// brighter than contrast blood; `blood_hu` is the brightest blood level of the histogram, so
/// blood of two levels, a saline chaser, is not taken for bone). A second pool kept automatically
/// that is bone: curation keeps one cluster. The largest cluster, where it is bone and a second
/// could be a heart half beside it (curate.h, could_be_heart_half; the spine is larger than a
/// heart whose other side is not enhanced): it is set aside, and curation runs again without it.
Curation without_bone_pool(const Model& m, const CurateParams& p, double blood_hu, Curation cur) {
  const double bone = kBrighterThanBlood * blood_hu;
  std::vector<char> excluded;
  for (int round = 0; round < 3 && cur.clean.clusters.size() >= 2; ++round) {
    const auto& c = cur.clean.clusters;
    if (!p.keep_clusters && cur.kept_clusters >= 2 && cluster_hu(m, c[1].members) > bone) {
      CurateParams one = p;
      one.keep_clusters = 1;
      return curate(m.flow, one, excluded, blood_not_bone(m, blood_hu));
    }
    if (!could_be_heart_half(c[0], c[1]) || cluster_hu(m, c[0].members) <= bone) break;
    excluded.resize(m.flow.maxima.size(), 0);
    for (int32_t x : c[0].members) excluded[static_cast<size_t>(x)] = 1;
    cur = curate(m.flow, p, excluded, blood_not_bone(m, blood_hu));
  }
  return cur;
}

/// Curates, triangulating more components while one left out could hold a cluster as large as
/// a kept one, or (with the number of clusters automatic) a separate pool of the heart.
void curate_widening(Model& m, const CurateParams& p, nlohmann::json& summary) {
  // Without a contrast peak (an isovalue given for such a scan) nothing is taken for bone.
  const double blood = m.levels ? m.levels->blood_mode : std::numeric_limits<double>::infinity();
  m.curation = without_bone_pool(m, p, blood, curate_chosen(m, p, blood, summary));
  const auto smallest_kept = [&] {
    const auto& clusters = m.curation.clean.clusters;
    const size_t k = std::min<size_t>(static_cast<size_t>(m.curation.kept_clusters), clusters.size());
    return k > 0 ? clusters[k - 1].volume : 0.0;
  };
  if (!p.keep_clusters && add_separate_pools(m, blood)) {
    build_chosen_flow(m, summary);
    m.curation = without_bone_pool(m, p, blood, curate_chosen(m, p, blood, summary));
  }
  while (widen_components(m.components, smallest_kept(), m.chosen)) {
    build_chosen_flow(m, summary);
    m.curation = without_bone_pool(m, p, blood, curate_chosen(m, p, blood, summary));
  }
}

/// The discarded in-manifolds' boundary (`part`: curation's, per maximum) and, as they are, the
/// components never triangulated.
SurfaceMesh discarded_with_untriangulated(const Model& m, const std::vector<int8_t>& part) {
  SurfaceMesh d = discarded_surface(m.flow, part);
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
          {"bone_ml", cur.bone_ml},
          {"great_vessels_ml", cur.great_vessels_ml},
          {"clusters", clusters},
          {kCleanSweepKey, sweep_json(cur.clean_sweep)},
          {kSplitSweepKey, sweep_json(cur.split_sweep)},
          {"untriangulated_components", skipped}};
}

void run_curate(Model& m, StageContext& c) {
  curate_widening(m, c.recipe.curate, c.summary);
  c.recipe.curate.rho_clean = m.curation.rho_clean;
  c.recipe.curate.rho_split = m.curation.rho_split;
  c.recipe.curate.keep_clusters = m.curation.kept_clusters;
  c.summary["curation"] = curation_json(m);
  // The surface of the clutter (bones, often most of the isosurface) is built and written beside
  // the segmentation. That stage replaces m.curation (a one-sided reading moves atoms between
  // parts), so the parts are copied here: a race ThreadSanitizer found. The flow complex and the
  // initial surface it reads are modified by no later stage.
  c.defer([&m, part = m.curation.part, path = c.file(files::kDiscarded)] {
    m.discarded = discarded_with_untriangulated(m, part);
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
