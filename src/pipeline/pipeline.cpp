#include "heartmesh/pipeline.h"

#include <algorithm>
#include <chrono>
#include <fstream>
#include <limits>
#include <map>

#include "core/atomic_file.h"
#include "heartmesh/curate.h"
#include "heartmesh/error.h"
#include "heartmesh/flow.h"
#include "heartmesh/labels.h"
#include "heartmesh/mesh_io.h"
#include "heartmesh/parallel.h"
#include "heartmesh/preprocess.h"
#include "heartmesh/report.h"
#include "heartmesh/surface.h"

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

/// Mesh quality, and the per-label volumes against `field_ml` (the same region integrated on the
/// distance field, interval_volume_per_label): the largest relative deviation over labels
/// holding at least 1 % of the field's volume.
/// Volume of the tetrahedra of each label, mm³.
std::map<int, double> tet_volume_per_label(const TetMesh& m) {
  std::map<int, double> per;
  for (size_t t = 0; t < m.tets.size(); ++t) {
    const auto& T = m.tets[t];
    const Vec3& a = m.vertices[static_cast<size_t>(T[0])];
    per[m.tet_labels[t]] +=
        dot(m.vertices[static_cast<size_t>(T[1])] - a, cross(m.vertices[static_cast<size_t>(T[2])] - a, m.vertices[static_cast<size_t>(T[3])] - a)) / 6.0;
  }
  return per;
}

json quality_json(const TetMesh& m, const std::array<double, 16>& field_mm3) {
  const TetQuality q = tet_quality(m);
  const SurfaceCheck c = check_surface(boundary_surface(m));
  json vol = json::object();
  std::array<double, 16> per{};
  for (const auto& [l, v] : tet_volume_per_label(m)) per[static_cast<size_t>(std::clamp(l, 0, 15))] += v;
  for (int l = 0; l < 16; ++l)
    if (per[static_cast<size_t>(l)] > 0) vol[std::string(label_name(l))] = per[static_cast<size_t>(l)] / 1000.0;
  json fvol = json::object();
  double ftotal = 0, worst = 0;
  for (double v : field_mm3) ftotal += v;
  for (int l = 0; l < 16; ++l) {
    const double f = field_mm3[static_cast<size_t>(l)];
    if (f > 0) fvol[std::string(label_name(l))] = f / 1000.0;
    if (f >= 0.01 * ftotal && f > 0) worst = std::max(worst, std::abs(per[static_cast<size_t>(l)] - f) / f);
  }
  return {{"field_volume_ml_per_label", fvol}, {"max_label_volume_deviation", worst},{"tetrahedra", m.tets.size()}, {"vertices", m.vertices.size()}, {"min_dihedral_deg", q.min_dihedral_deg},
          {"max_dihedral_deg", q.max_dihedral_deg}, {"min_radius_ratio", q.min_radius_ratio}, {"inverted", q.inverted},
          {"degenerate", q.degenerate}, {"dihedral_histogram_10deg", q.dihedral_histogram}, {"volume_ml", q.volume_mm3 / 1000.0},
          {"volume_ml_per_label", vol}, {"boundary_closed_manifold", c.watertight() && c.oriented()},
          {"boundary_open_edges", c.boundary_edges}, {"boundary_nonmanifold_edges", c.nonmanifold_edges}};
}

/// Nearest-voxel label of a point.
int16_t label_at(const LabelMap& m, const Vec3& p) {
  const Vec3 q = m.grid.to_index(p);
  const int64_t i = std::clamp<int64_t>(std::lround(q.x), 0, m.grid.size[0] - 1), j = std::clamp<int64_t>(std::lround(q.y), 0, m.grid.size[1] - 1),
                k = std::clamp<int64_t>(std::lround(q.z), 0, m.grid.size[2] - 1);
  return m.at(i, j, k);
}

/// Tetrahedron labels from the nearest compartment; boundary tags by which isosurface a face
/// lies on (g = 0: endocardium of its compartment; g = iso: epicardium).
void label_mesh(TetMesh& m, const DistanceVolume& d, bool wall) {
  const Field g = grid_field(d.g);
  parallel_for(static_cast<long>(m.tets.size()), 1 << 14, [&](long b, long e) {
    for (long t = b; t < e; ++t) {
      Vec3 c{};
      for (int32_t v : m.tets[static_cast<size_t>(t)]) c += m.vertices[static_cast<size_t>(v)];
      const int16_t l = label_at(d.nearest, c / 4.0);
      m.tet_labels[static_cast<size_t>(t)] = is_compartment(l) ? l : static_cast<int16_t>(kMyocardium);
    }
  });
  parallel_for(static_cast<long>(m.boundary.size()), 1 << 14, [&](long b, long e) {
    for (long f = b; f < e; ++f) {
      Vec3 c{};
      for (int32_t v : m.boundary[static_cast<size_t>(f)]) c += m.vertices[static_cast<size_t>(v)];
      c = c / 3.0;
      const int16_t l = label_at(d.nearest, c);
      const bool outer = wall && g.f(c) > 0.5 * d.iso;
      m.boundary_tags[static_cast<size_t>(f)] = outer ? kEpicardiumTag : static_cast<int16_t>(kEndocardiumTag + (is_compartment(l) ? l : 0));
    }
  });
}

/// A tetrahedral mesh in every export format (.vtu, .msh, .mesh, .elem + .pts), the formats
/// written concurrently (independent files, each written whole then renamed).
void write_tet_mesh_formats(const TetMesh& m, const fs::path& stem) {
  static const char* const kExt[] = {".msh", ".mesh", ".elem", ".vtu"};
  parallel_for(4, 1, [&](long b, long e) {
    for (long i = b; i < e; ++i) write_tet_mesh(m, stem.string() + kExt[i]);
  });
}

/// Labels of the combined mesh (mesh_io.h): muscle tetrahedra as in the wall mesh, blood ones
/// kBloodLabelOffset + compartment; outer faces tagged as in the wall mesh, and the interface
/// (endocardium) appended to the boundary, tagged by compartment. Returns its quality summary.
json label_combined(TetMesh& m, const DistanceVolume& d) {
  const TetQuality q = tet_quality(m);
  const SurfaceCheck c = check_surface(boundary_surface(m));  // the outer boundary alone
  std::vector<char> blood(m.tets.size());
  for (size_t t = 0; t < m.tets.size(); ++t) blood[t] = m.tet_labels[t] == 0;
  label_mesh(m, d, true);
  for (size_t t = 0; t < m.tets.size(); ++t)
    if (blood[t]) m.tet_labels[t] = static_cast<int16_t>(kBloodLabelOffset + (is_compartment(m.tet_labels[t]) ? m.tet_labels[t] : 0));
  json vol = json::object();
  for (const auto& [l, v] : tet_volume_per_label(m)) vol[std::to_string(l)] = v / 1000.0;
  for (const auto& f : m.interface) {
    const Vec3 ctr = (m.vertices[static_cast<size_t>(f[0])] + m.vertices[static_cast<size_t>(f[1])] + m.vertices[static_cast<size_t>(f[2])]) / 3.0;
    const int16_t l = label_at(d.nearest, ctr);
    m.boundary.push_back(f);
    m.boundary_tags.push_back(static_cast<int16_t>(kEndocardiumTag + (is_compartment(l) ? l : 0)));
  }
  return {{"tetrahedra", m.tets.size()}, {"vertices", m.vertices.size()}, {"min_dihedral_deg", q.min_dihedral_deg},
          {"max_dihedral_deg", q.max_dihedral_deg}, {"min_radius_ratio", q.min_radius_ratio}, {"inverted", q.inverted},
          {"degenerate", q.degenerate}, {"dihedral_histogram_10deg", q.dihedral_histogram}, {"volume_ml", q.volume_mm3 / 1000.0},
          {"volume_ml_per_label", vol}, {"interface_faces", m.interface.size()},
          {"outer_boundary_closed_manifold", c.watertight() && c.oriented()}, {"outer_boundary_open_edges", c.boundary_edges},
          {"outer_boundary_nonmanifold_edges", c.nonmanifold_edges}};
}

}  // namespace

PipelineResult run_pipeline(const Volume& input, const Recipe& recipe, const fs::path& out, Stage until, const StageLog& log) {
  RunOptions o;
  o.until = until;
  o.log = log;
  return run_pipeline(input, recipe, out, o);
}

PipelineResult run_pipeline(const Volume& input, const Recipe& recipe_in, const fs::path& out, const RunOptions& opt) {
  PipelineResult res;
  Recipe& r = res.recipe;
  r = recipe_in;
  json& S = res.summary;
  fs::create_directories(out);
  std::error_code ec;
  // A stale summary or report must not vouch for a new run that may fail.
  fs::remove(out / "summary.json", ec);
  fs::remove(out / "report.html", ec);
  Stopwatch total;
  Stopwatch w;
  const auto start = [&](Stage s) {
    w = Stopwatch{};
    if (opt.log) opt.log(stage_name(s), 0.0, 0.0);
  };
  // `moved`: seconds of work done in this stage's block that belong to another stage.
  const auto done = [&](Stage s, double moved = 0.0) {
    S["timings"][stage_name(s)] = w.seconds() + moved;
    S["peak_memory_mb"] = peak_memory_mb();
    if (opt.log) opt.log(stage_name(s), 1.0, w.seconds() + moved);
  };
  const auto finish = [&] {
    S["timings"]["total"] = total.seconds();
    S["peak_memory_mb"] = peak_memory_mb();
    write_json(r.to_json(), out / "recipe.json");
    write_json(S, out / "summary.json");
    return res;
  };
  const bool resume = opt.from >= Stage::Offset;
  if (resume && !fs::exists(out / "summary_stages.json"))
    throw InvalidInput("cannot start at '" + stage_name(opt.from) + "': " + out.string() + " holds no earlier run");
  if (opt.from > Stage::Offset && !fs::exists(out / "distance.nii.gz"))
    throw InvalidInput("cannot start at '" + stage_name(opt.from) + "': " + out.string() + " holds no distance volume");

  SurfaceMesh initial, curated, discarded, walls, inner, cut_vessels;
  Segmentation seg;
  std::vector<int16_t> tet_label;  // the compartment of every tetrahedron (seg.label_of_tet)
  LabelMap labels;
  json stages_done = resume ? json::parse(std::ifstream(out / "summary_stages.json")) : json::object();
  if (resume) S = stages_done;

  if (!resume) {
    // Surface.
    start(Stage::Surface);
    const double max_spacing = std::max({input.grid.spacing.x, input.grid.spacing.y, input.grid.spacing.z});
    if (r.smooth_mm < 0) r.smooth_mm = 0.5 * max_spacing;  // half a voxel: noise down, anatomy kept
    const Volume ct = r.smooth_mm > 0 ? gaussian_smooth(input, r.smooth_mm) : input;
    if (!r.isovalue) {
      const IsovalueChoice c = auto_isovalue(ct);
      r.isovalue = c.isovalue;
      S["isovalue"] = {{"value", c.isovalue}, {"tissue_peak", c.tissue_mode}, {"blood_peak", c.blood_mode}};
    } else {
      S["isovalue"] = {{"value", *r.isovalue}};
    }
    initial = extract_surface(ct, *r.isovalue);
    write_surface(initial, out / "initial_surface.ply");
    S["surface"] = {{"vertices", initial.vertices.size()}, {"triangles", initial.triangles.size()}};
    done(Stage::Surface);
    if (opt.until == Stage::Surface) return finish();

    // Flow.
    start(Stage::Flow);
    // Only the surface components that can hold the kept heart are triangulated (curate.h,
    // widen_components); the rest go to the discarded surface as they are.
    std::vector<int32_t> component_of;
    const std::vector<SurfaceComponent> components = surface_components(initial, input.grid, component_of);
    std::vector<char> chosen = first_components(components);
    const auto chosen_triangles = [&](bool want) {
      std::vector<char> keep(initial.triangles.size());
      for (size_t t = 0; t < keep.size(); ++t) keep[t] = (chosen[static_cast<size_t>(component_of[t])] != 0) == want;
      return select_triangles(initial, keep);
    };
    FlowTimings ft;
    FlowComplex fc = build_flow(chosen_triangles(true), {}, &ft);
    const auto flow_summary = [&] {
      int64_t in_maxima = 0, n_chosen = 0;
      for (const auto& m : fc.maxima) in_maxima += m.in;
      for (char c : chosen) n_chosen += c;
      S["flow"] = {{"samples", fc.points.size()}, {"tetrahedra", fc.tets.size()}, {"maxima", fc.maxima.size()},
                   {"in_maxima", in_maxima}, {"saddle_pairs", fc.saddles.size()},
                   {"surface_components", {{"total", components.size()}, {"triangulated", n_chosen}, {"surface_samples", initial.vertices.size()}}},
                   {"seconds", {{"delaunay", ft.delaunay}, {"flow", ft.flow}, {"manifolds", ft.manifolds}}}};
    };
    flow_summary();
    done(Stage::Flow);

    // Curation.
    start(Stage::Curate);
    CurateParams cp;
    cp.rho_clean = r.rho_clean;
    cp.rho_split = r.rho_split;
    cp.keep_clusters = r.keep_clusters;
    // Curation of the chosen components; when they cannot be curated (no blood pool, no left /
    // right split: the most voluminous component was not the heart's), every component is.
    const auto curate_chosen = [&] {
      try {
        return curate(fc, cp);
      } catch (const EmptyResult&) {
        if (std::all_of(chosen.begin(), chosen.end(), [](char c) { return c != 0; })) throw;
        std::fill(chosen.begin(), chosen.end(), 1);
        fc = build_flow(chosen_triangles(true), {}, &ft);
        flow_summary();
        return curate(fc, cp);
      }
    };
    Curation cur = curate_chosen();
    // A component left out could hold a cluster as large as a kept one: triangulate it too.
    const auto smallest_kept = [&] {
      const size_t k = std::min<size_t>(static_cast<size_t>(std::max(1, cp.keep_clusters)), cur.clean.clusters.size());
      return k > 0 ? cur.clean.clusters[k - 1].volume : 0.0;
    };
    while (widen_components(components, smallest_kept(), chosen)) {
      fc = build_flow(chosen_triangles(true), {}, &ft);
      flow_summary();
      cur = curate_chosen();
    }
    r.rho_clean = cur.rho_clean;
    r.rho_split = cur.rho_split;
    // The heart is the kept cluster without the vessels that anatomy leaves out of it: veins
    // opening into the atria and the aorta's branches, which join through openings as wide as
    // the chambers' so that no rho separates them (docs/DESIGN.md, "Flow and curation"). Which
    // they are follows from the compartments, so the atoms are named here (from the recipe when
    // it has assignments), and the curated surface and label map are the model's blood pool. The
    // naming's time counts as segmentation's.
    SegmentParams sp;
    sp.assignments = r.assignments;
    sp.whole_heart = r.whole_heart;
    sp.ct = &ct;
    sp.isovalue = *r.isovalue;
    Stopwatch naming;
    seg = segment(fc, cur, sp);
    const double naming_seconds = naming.seconds();
    r.assignments = seg.assignments;
    // Per tetrahedron: `heart` holds its curation part when it lies in a compartment, `cut` is 1
    // for the cut vessels (kept by curation's rule but in no compartment, veins' stubs included).
    tet_label = seg.label_of_tet(fc);
    std::vector<int16_t> heart(fc.tets.size(), 0), cut(fc.tets.size(), 0);
    for (size_t t = 0; t < fc.tets.size(); ++t) {
      if (!fc.tet_in(static_cast<int32_t>(t))) continue;
      const int8_t p = cur.part[static_cast<size_t>(fc.manifold[t])];
      if (p > 0 && tet_label[t] > 0) heart[t] = p;
      if (p > 0 && tet_label[t] == 0) cut[t] = 1;
    }
    // The label map on the CT's grid (a compressed file of the whole scan) is written beside
    // the surfaces.
    parallel_invoke(
        [&] { write_label_map(rasterize_tets(fc, input.grid, heart), out / "curated_labels.nii.gz"); },
        [&] {
          // Shown grey in the report, restorable by editing the recipe's "none" list.
          cut_vessels = labelled_faces(fc, cut, FaceRule::DifferentValue);
          write_surface(cut_vessels, out / "cut_vessels.ply");
          curated = labelled_faces(fc, heart, FaceRule::DifferentValue);
          discarded = discarded_surface(fc, cur.part);
          const SurfaceMesh untouched = chosen_triangles(false);
          const auto base = static_cast<int32_t>(discarded.vertices.size());
          discarded.vertices.insert(discarded.vertices.end(), untouched.vertices.begin(), untouched.vertices.end());
          discarded.normals.insert(discarded.normals.end(), untouched.normals.begin(), untouched.normals.end());
          for (const auto& t : untouched.triangles)
            discarded.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
          discarded.labels.resize(discarded.triangles.size(), 0);
          write_surface(curated, out / "curated.vtp");
          write_surface(curated, out / "curated.ply");
          write_surface(discarded, out / "discarded.ply");
        });
    json clusters = json::array();
    for (const auto& c : cur.clean.clusters) {
      if (clusters.size() >= 50) break;
      clusters.push_back({{"volume_ml", c.volume / 1000.0}, {"hmax_mm", c.hmax}, {"tetrahedra", c.tet_count},
                          {"centroid_mm", {c.centroid.x, c.centroid.y, c.centroid.z}}, {"maxima", c.members.size()}});
    }
    json sweep = json::array(), split_sweep = json::array();
    for (const auto& s : cur.clean_sweep) sweep.push_back({s.rho, s.clusters, s.largest_ml, s.second_ml});
    for (const auto& s : cur.split_sweep) split_sweep.push_back({s.rho, s.clusters, s.largest_ml, s.second_ml});
    S["curation"] = {{"rho_clean", cur.rho_clean},
                     {"rho_split", cur.rho_split},
                     {"kept_ml", cur.kept_ml},
                     {"left_ml", cur.left_ml},
                     {"right_ml", cur.right_ml},
                     {"discarded_ml", cur.discarded_ml},
                     {"cut_vessels_ml", seg.cut_vessels_ml},
                     {"clusters", clusters},
                     {"clean_sweep [rho, clusters, largest_ml, second_ml]", sweep},
                     {"split_sweep [rho, clusters, largest_ml, second_ml]", split_sweep}};
    {
      json skipped = json::array();
      std::vector<size_t> order;
      for (size_t k = 0; k < components.size(); ++k)
        if (!chosen[k] && components[k].volume_mm3 > 0) order.push_back(k);
      std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return components[a].volume_mm3 > components[b].volume_mm3; });
      for (size_t k : order) {
        if (skipped.size() >= 20) break;
        skipped.push_back({{"volume_ml", components[k].volume_mm3 / 1000.0}, {"triangles", components[k].triangles}});
      }
      S["curation"]["untriangulated_components"] = skipped;
    }
    write_json(S["curation"], out / "clusters.json");
    done(Stage::Curate,
         opt.until == Stage::Curate ? 0.0 : -naming_seconds);  // a run that stops here has no segment stage to count it
    if (opt.until == Stage::Curate) return finish();

    // Segmentation.
    start(Stage::Segment);
    const std::vector<int16_t>& tl = tet_label;
    parallel_invoke(
        [&] {
          labels = rasterize_tets(fc, input.grid, tl);
          write_label_map(labels, out / "labels.nii.gz");
          write_json(label_table_json(false), out / "labels.json");
          if (r.totalsegmentator_labels) {
            write_label_map(to_totalsegmentator(labels), out / "labels_totalsegmentator.nii.gz");
            write_json(label_table_json(true), out / "labels_totalsegmentator.json");
          }
        },
        [&] {
          walls = compartment_surfaces(fc, tl);
          write_surface(walls, out / "compartments.vtp");
          write_surface(walls, out / "compartments.ply");
          for (int l = kLV; l <= kPA; ++l) {
            std::vector<char> keep(walls.triangles.size());
            for (size_t t = 0; t < keep.size(); ++t) keep[t] = walls.labels[t] == l;
            write_surface(select_triangles(walls, keep), out / ("inner_wall_" + std::string(label_name(l)) + ".ply"));
          }
          inner = inner_wall(fc, tl);
          write_surface(inner, out / "inner_wall.ply");
        });
    json comps = json::object();
    for (int l = kLV; l <= kPA; ++l) {
      const auto& c = seg.compartments[static_cast<size_t>(l)];
      comps[std::string(label_name(l))] = {{"volume_ml", c.volume_ml}, {"area_mm2", c.area_mm2}, {"confidence", c.confidence}, {"atoms", c.pieces}};
    }
    S["segmentation"] = {{"compartments", comps},
                         {"naming", seg.from_recipe ? "recipe" : "automatic"},
                         {"cut_vessels_ml", seg.cut_vessels_ml},
                         {"vein_stubs_ml", seg.vein_stubs_ml},
                         {"artery_by_walls_ml", {{"AO", seg.artery_by_walls_ml[0]}, {"PA", seg.artery_by_walls_ml[1]}}},
                         {"warnings", seg.warnings}};
    done(Stage::Segment, naming_seconds);
    write_json(S, out / "summary_stages.json");  // what a later --from offset starts from
    if (opt.until == Stage::Segment) return finish();
  } else {
    labels = read_label_map(out / "labels.nii.gz");
    inner = read_surface(out / "inner_wall.ply");
    initial = read_surface(out / "initial_surface.ply");
    curated = read_surface(out / "curated.ply");
    discarded = read_surface(out / "discarded.ply");
    walls = read_surface(out / "compartments.ply");
    if (std::filesystem::exists(out / "cut_vessels.ply")) cut_vessels = read_surface(out / "cut_vessels.ply");
  }

  // Offset.
  DistanceVolume dv;
  SurfaceMesh outer;
  if (opt.from <= Stage::Offset) {
    start(Stage::Offset);
    S.erase("mesh");  // meshes of an earlier run do not belong to this distance volume
    // The sign comes from the inner wall itself (ray parity), so that g is continuous: a sign
    // taken from a voxel mask would flip where the mask and the wall disagree by a voxel.
    dv = generalized_distance(inner, LabelMap{}, r.offset);
    float_exact_grid(dv);  // what distance.nii.gz holds: a restart at the mesh stage meshes the same field
    // The compressed volume files (single-threaded deflate) are written beside the outer wall
    // and the thickness report.
    std::array<ThicknessStats, 7> th;
    parallel_invoke(
        [&] {
          write_volume(dv.g, out / "distance.nii.gz");
          write_volume(dv.g, out / "distance.nrrd");
        },
        [&] {
          write_volume(dv.g, out / "distance.rawiv");
          write_label_map(dv.nearest, out / "nearest_compartment.nii.gz");
          outer = outer_wall(dv);
          write_surface(outer, out / "outer_wall.ply");
          write_surface(outer, out / "outer_wall.vtp");
          th = wall_thickness(inner, dv, r.offset);
        });
    json tj = json::object();
    for (int l = kLV; l <= kPA; ++l) {
      const auto& t = th[static_cast<size_t>(l)];
      tj[std::string(label_name(l))] = {{"requested_mm", r.offset.thickness_mm[static_cast<size_t>(l)]}, {"mean_mm", t.mean},
                                       {"p5_mm", t.p5}, {"p95_mm", t.p95}, {"samples", t.samples}};
    }
    S["offset"] = {{"grid", dv.g.grid.size}, {"spacing_mm", dv.g.grid.spacing.x}, {"thickness", tj}};
    done(Stage::Offset);
    write_json(S, out / "summary_stages.json");
    if (opt.until == Stage::Offset) return finish();
  } else {
    dv.g = read_volume(out / "distance.nii.gz");
    dv.nearest = read_label_map(out / "nearest_compartment.nii.gz");
    dv.iso = r.offset.iso;
    outer = read_surface(out / "outer_wall.ply");
  }

  // Meshes (reused from OUT when the run starts at the report).
  TetMesh wall;
  if (opt.from == Stage::Report) {
    if (!stages_done.contains("mesh") || !fs::exists(out / "wall.vtu"))
      throw InvalidInput("cannot start at 'report': " + out.string() + " holds no meshes of an earlier run");
    wall = read_vtu(out / "wall.vtu");
  } else {
    start(Stage::Mesh);
    StuffParams sp;
    sp.spacing_mm = r.lattice_mm;
    sp.alpha_long = r.alpha_long;
    sp.alpha_short = r.alpha_short;
    sp.graded = r.graded;
    sp.grading_levels = r.grading_levels;
    wall = stuff(interval_field(grid_field(dv.g), 0.0, dv.iso), sp);
    label_mesh(wall, dv, true);
    // The wall's files and quality are written while the blood is stuffed (largely serial
    // formatting and I/O beside a parallel stage; independent files, each written whole).
    TetMesh blood;
    json wall_quality;
    parallel_invoke(
        [&] {
          write_tet_mesh_formats(wall, out / "wall");
          const SurfaceMesh wall_boundary = boundary_surface(wall);
          write_surface(wall_boundary, out / "wall_boundary.vtp");
          write_surface(wall_boundary, out / "wall_boundary.stl");
          wall_quality = quality_json(wall, interval_volume_per_label(dv, 0.0, dv.iso));
        },
        [&] {
          if (!r.blood_mesh) return;
          blood = stuff(grid_field(dv.g), sp);
          label_mesh(blood, dv, false);
        });
    S["mesh"]["wall"] = wall_quality;
    if (r.blood_mesh) {
      json blood_quality;
      parallel_invoke([&] { write_tet_mesh_formats(blood, out / "blood"); },
                      [&] { blood_quality = quality_json(blood, interval_volume_per_label(dv, -std::numeric_limits<double>::infinity(), 0.0)); });
      S["mesh"]["blood"] = blood_quality;
    }
    // Meshes this run does not make must not survive from an earlier run into the same folder.
    for (const auto& [made, name] : {std::pair{r.blood_mesh, "blood"}, std::pair{r.combined_mesh, "heart"}})
      if (!made)
        for (const char* ext : {".vtu", ".msh", ".mesh", ".elem", ".pts"}) fs::remove(out / (std::string(name) + ext), ec);
    if (r.combined_mesh) {
      TetMesh heart = stuff_regions(grid_field(dv.g), 0.0, dv.iso, sp);
      S["mesh"]["combined"] = label_combined(heart, dv);
      write_tet_mesh_formats(heart, out / "heart");
    }
    done(Stage::Mesh);
    write_json(S, out / "summary_stages.json");  // what a later --from report starts from
    if (opt.until == Stage::Mesh) return finish();
  }

  // Report.
  start(Stage::Report);
  ReportInputs ri;
  ri.ct = &input;
  ri.labels = &labels;
  ri.distance = &dv;
  ri.initial = &initial;
  ri.curated = &curated;
  ri.discarded = &discarded;
  ri.compartments = &walls;
  ri.cut_vessels = &cut_vessels;
  ri.outer = &outer;
  ri.wall = &wall;
  S["timings"]["report"] = 0.0;
  ri.summary = S;
  write_report(ri, out / "report.html");
  done(Stage::Report);
  return finish();
}

}  // namespace heartmesh
