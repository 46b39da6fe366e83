#include "heartmesh/pipeline.h"

#include <chrono>
#include <fstream>

#include "core/atomic_file.h"
#include "heartmesh/error.h"
#include "heartmesh/labels.h"
#include "heartmesh/preprocess.h"

namespace heartmesh {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

struct Stopwatch {
  std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
  double seconds() const { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); }
};

void write_json(const json& j, const fs::path& p) {
  write_atomically(p, [&](const fs::path& tmp) {
    std::ofstream os(tmp);
    os << j.dump(2) << "\n";
    if (!os) throw IoError("cannot write " + p.string());
  });
}

}  // namespace

PipelineResult run_pipeline(const Volume& input, const Recipe& recipe_in, const fs::path& out, Stage until, const StageLog& log) {
  PipelineResult res;
  Recipe& r = res.recipe;
  r = recipe_in;
  json& S = res.summary;
  fs::create_directories(out);
  std::error_code ec;
  fs::remove(out / "summary.json", ec);  // a stale summary must not vouch for a new, failed run
  const auto done = [&](const std::string& stage, const Stopwatch& w) {
    S["timings"][stage] = w.seconds();
    if (log) log(stage, w.seconds());
  };

  // Surface.
  Stopwatch w;
  double max_spacing = std::max({input.grid.spacing.x, input.grid.spacing.y, input.grid.spacing.z});
  if (r.smooth_mm < 0) r.smooth_mm = 0.5 * max_spacing;  // half a voxel: noise down, anatomy kept
  const Volume ct = r.smooth_mm > 0 ? gaussian_smooth(input, r.smooth_mm) : input;
  if (!r.isovalue) {
    const IsovalueChoice c = auto_isovalue(ct);
    r.isovalue = c.isovalue;
    S["isovalue"] = {{"value", c.isovalue}, {"tissue_peak", c.tissue_mode}, {"blood_peak", c.blood_mode}};
  }
  const SurfaceMesh surface = extract_surface(ct, *r.isovalue);
  write_surface(surface, out / "initial_surface.ply");
  S["surface"] = {{"vertices", surface.vertices.size()}, {"triangles", surface.triangles.size()}};
  done("surface", w);
  if (until == Stage::Surface) {
    write_json(r.to_json(), out / "recipe.json");
    write_json(S, out / "summary.json");
    return res;
  }

  // Flow.
  w = Stopwatch{};
  FlowTimings ft;
  const FlowComplex fc = build_flow(surface, {}, &ft);
  int64_t in_maxima = 0;
  for (const auto& m : fc.maxima) in_maxima += m.in;
  S["flow"] = {{"samples", fc.points.size()}, {"tetrahedra", fc.tets.size()}, {"maxima", fc.maxima.size()},
               {"in_maxima", in_maxima}, {"saddle_pairs", fc.saddles.size()},
               {"seconds", {{"delaunay", ft.delaunay}, {"flow", ft.flow}, {"manifolds", ft.manifolds}}}};
  done("flow", w);

  // Curation.
  w = Stopwatch{};
  CurateParams cp;
  cp.rho_clean = r.rho_clean;
  cp.rho_split = r.rho_split;
  cp.keep_clusters = r.keep_clusters;
  const Curation cur = curate(fc, cp);
  r.rho_clean = cur.rho_clean;
  r.rho_split = cur.rho_split;
  write_surface(kept_surface(fc, cur.part), out / "curated.vtp");
  write_surface(kept_surface(fc, cur.part), out / "curated.ply");
  write_surface(discarded_surface(fc, cur.part), out / "discarded.ply");
  std::vector<int16_t> tet_part(fc.tets.size(), 0);
  for (size_t t = 0; t < fc.tets.size(); ++t) {
    const int32_t m = fc.manifold[t];
    if (m >= 0 && fc.maxima[static_cast<size_t>(m)].in) tet_part[t] = cur.part[static_cast<size_t>(m)];
  }
  write_label_map(rasterize_tets(fc, input.grid, tet_part), out / "curated_labels.nii.gz");
  json clusters = json::array();
  for (const auto& c : cur.clean.clusters) {
    if (clusters.size() >= 50) break;
    clusters.push_back({{"volume_ml", c.volume / 1000.0}, {"hmax_mm", c.hmax}, {"tetrahedra", c.tet_count},
                        {"centroid_mm", {c.centroid.x, c.centroid.y, c.centroid.z}}, {"maxima", c.members.size()}});
  }
  json sweep = json::array();
  for (const auto& s : cur.clean_sweep) sweep.push_back({s.rho, s.clusters, s.largest_ml, s.second_ml});
  json split_sweep = json::array();
  for (const auto& s : cur.split_sweep) split_sweep.push_back({s.rho, s.clusters, s.largest_ml, s.second_ml});
  S["curation"] = {{"rho_clean", cur.rho_clean}, {"rho_split", cur.rho_split}, {"kept_ml", cur.kept_ml},
                   {"left_ml", cur.left_ml}, {"right_ml", cur.right_ml}, {"discarded_ml", cur.discarded_ml},
                   {"clusters", clusters}, {"clean_sweep [rho, clusters, largest_ml, second_ml]", sweep},
                   {"split_sweep [rho, clusters, largest_ml, second_ml]", split_sweep}};
  write_json(S["curation"], out / "clusters.json");
  done("curate", w);
  if (until == Stage::Curate) {
    write_json(r.to_json(), out / "recipe.json");
    write_json(S, out / "summary.json");
    return res;
  }

  // Segmentation.
  w = Stopwatch{};
  SegmentParams sp;
  sp.assignments = r.assignments;
  const Segmentation seg = segment(fc, cur, sp);
  r.assignments = seg.assignments;
  const std::vector<int16_t> tl = seg.label_of_tet(fc);
  const SurfaceMesh walls = compartment_surfaces(fc, tl);
  write_surface(walls, out / "compartments.vtp");
  write_surface(walls, out / "compartments.ply");
  for (int l = kLV; l <= kPA; ++l) {
    std::vector<char> keep(walls.triangles.size());
    for (size_t t = 0; t < keep.size(); ++t) keep[t] = walls.labels[t] == l;
    write_surface(select_triangles(walls, keep), out / ("inner_wall_" + std::string(label_name(l)) + ".ply"));
  }
  const LabelMap labels = rasterize_tets(fc, input.grid, tl);
  write_label_map(labels, out / "labels.nii.gz");
  write_json(label_table_json(false), out / "labels.json");
  if (r.totalsegmentator_labels) {
    write_label_map(to_totalsegmentator(labels), out / "labels_totalsegmentator.nii.gz");
    write_json(label_table_json(true), out / "labels_totalsegmentator.json");
  }
  json comps = json::object();
  for (int l = kLV; l <= kPA; ++l) {
    const auto& c = seg.compartments[static_cast<size_t>(l)];
    comps[std::string(label_name(l))] = {{"volume_ml", c.volume_ml}, {"area_mm2", c.area_mm2}, {"confidence", c.confidence}, {"atoms", c.pieces}};
  }
  S["segmentation"] = {{"compartments", comps}, {"warnings", seg.warnings}};
  done("segment", w);
  write_json(r.to_json(), out / "recipe.json");
  write_json(S, out / "summary.json");
  return res;
}

}  // namespace heartmesh
