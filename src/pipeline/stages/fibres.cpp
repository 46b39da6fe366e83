// Stage "fibres": the ventricles' model (fibres.h) from the wall mesh: rule-based fibres and
// ventricular coordinates, written for ParaView (.vtu with the fields), Gmsh (.msh) and openCARP
// (.pts/.elem, .lon, a .surf/.vtx pair per surface).
#include <algorithm>
#include <cmath>
#include <numbers>

#include "heartmesh/error.h"
#include "heartmesh/fibres.h"
#include "heartmesh/labels.h"
#include "heartmesh/mesh_io.h"
#include "heartmesh/parallel.h"
#include "heartmesh/valves.h"
#include "pipeline/files.h"
#include "pipeline/stage.h"

namespace heartmesh::pipeline {

namespace {

/// The tag of each of files::kVentricleSurfaces.
constexpr std::array<int16_t, files::kVentricleSurfaces.size()> kTags = {
    kEndocardiumTag + kLV, kEndocardiumTag + kRV, kRvSeptumTag,         kEpicardiumTag, kMitralAnnulusTag,
    kTricuspidAnnulusTag,  kAorticAnnulusTag,     kPulmonaryAnnulusTag, kBaseTag};

/// Each surface's tag, faces and area.
nlohmann::json surfaces_json(const TetMesh& m) {
  nlohmann::json j = nlohmann::json::object();
  for (size_t s = 0; s < kTags.size(); ++s) {
    size_t n = 0;
    double area = 0;
    for (size_t f = 0; f < m.boundary.size(); ++f)
      if (m.boundary_tags[f] == kTags[s]) {
        const auto& q = m.boundary[f];
        const Vec3& a = m.vertices[static_cast<size_t>(q[0])];
        area += 0.5 * norm(cross(m.vertices[static_cast<size_t>(q[1])] - a, m.vertices[static_cast<size_t>(q[2])] - a));
        ++n;
      }
    j[files::kVentricleSurfaces[s]] = {{"tag", kTags[s]}, {"faces", n}, {"area_mm2", area}};
  }
  return j;
}

void remove_ventricle_files(const std::filesystem::path& out) {
  std::error_code ec;
  for (const char* ext : files::kTetMeshFiles)
    std::filesystem::remove(out / (std::string(files::kVentriclesStem) + ext), ec);
  std::filesystem::remove(out / files::kVentriclesLon, ec);
  std::filesystem::remove_all(out / files::kVentriclesMeshComplete, ec);
  for (const char* s : files::kVentricleSurfaces)
    for (const char* ext : files::kCarpSurfaceExtensions)
      std::filesystem::remove(out / (std::string(files::kVentriclesStem) + "_" + s + ext), ec);
}

MeshArray vectors(const char* name, const std::vector<Vec3>& v) {
  MeshArray a{name, 3, {}};
  a.values.reserve(3 * v.size());
  for (const Vec3& x : v)
    for (double c : {x.x, x.y, x.z}) a.values.push_back(static_cast<float>(c));
  return a;
}
template <typename T>
MeshArray scalars(const char* name, const std::vector<T>& v) {
  MeshArray a{name, 1, {}};
  a.values.reserve(v.size());
  for (T x : v) a.values.push_back(static_cast<float>(x));
  return a;
}

/// The helix angle of the tetrahedra on each surface (endocardium: seen from its cavity), as the
/// median and the 5th and 95th percentiles: the fibres' check against the rule's angles.
nlohmann::json helix_json(const Ventricles& v, int16_t tag, bool inward) {
  std::vector<double> h;
  for (size_t f = 0; f < v.mesh.boundary.size(); ++f) {
    if (v.mesh.boundary_tags[f] != tag) continue;
    const auto& q = v.mesh.boundary[f];
    const Vec3& a = v.mesh.vertices[static_cast<size_t>(q[0])];
    const Vec3 n =
        cross(v.mesh.vertices[static_cast<size_t>(q[1])] - a, v.mesh.vertices[static_cast<size_t>(q[2])] - a);
    h.push_back(helix_angle_deg(v.fibre[static_cast<size_t>(v.boundary_tet[f])], inward ? -n : n, v.long_axis));
  }
  if (h.empty()) return nullptr;
  std::sort(h.begin(), h.end());
  const auto at = [&](double q) { return h[static_cast<size_t>(q * static_cast<double>(h.size() - 1))]; };
  return {{"faces", h.size()}, {"median", at(0.5)}, {"p05", at(0.05)}, {"p95", at(0.95)}};
}

void run_fibres(Model& m, StageContext& c) {
  const FibreStageParams& p = c.recipe.fibres;
  remove_ventricle_files(c.out);
  nlohmann::json& j = c.summary["fibres"];
  m.ventricles = {};
  m.fibres.clear();
  if (!p.ventricles) {
    j = {{"made", false}, {"why", "off in the recipe (fibres.ventricles)"}};
    return;
  }
  Ventricles v;
  try {
    v = ventricles(m.wall, p.rules);
  } catch (const EmptyResult& e) {  // no LV, no endocardium, epicardium or base
    j = {{"made", false}, {"why", e.what()}};
    return;
  } catch (const InvalidInput& e) {  // a Laplace problem without a fixed vertex or not converged
    j = {{"made", false}, {"why", e.what()}};
    return;
  }
  std::array<double, 2> volume{};
  for (size_t t = 0; t < v.mesh.tets.size(); ++t) {
    const auto& q = v.mesh.tets[t];
    const Vec3& a = v.mesh.vertices[static_cast<size_t>(q[0])];
    volume[v.mesh.tet_labels[t] == kLV ? 0 : 1] +=
        dot(v.mesh.vertices[static_cast<size_t>(q[1])] - a,
            cross(v.mesh.vertices[static_cast<size_t>(q[2])] - a, v.mesh.vertices[static_cast<size_t>(q[3])] - a)) /
        6.0;
  }
  const Vec3 apex = v.mesh.vertices[static_cast<size_t>(v.apex)];
  j = {{"made", true},
       {"tetrahedra", v.mesh.tets.size()},
       {"vertices", v.mesh.vertices.size()},
       {"wall_volume_ml", {{"LV", volume[0] / 1000.0}, {"RV", volume[1] / 1000.0}}},
       {"dropped_ml", v.dropped_mm3 / 1000.0},
       {"apex_mm", {apex.x, apex.y, apex.z}},
       {"long_axis", {v.long_axis.x, v.long_axis.y, v.long_axis.z}},
       {"surfaces", surfaces_json(v.mesh)},
       {"solver",
        {{"method", "Eigen ConjugateGradient, diagonal preconditioner"},
         {"transmural_iterations", v.stats.transmural_iterations},
         {"transmural_residual", v.stats.transmural_residual},
         {"apicobasal_iterations", v.stats.apicobasal_iterations},
         {"apicobasal_residual", v.stats.apicobasal_residual}}},
       {"helix_deg",
        {{"lv_endocardium", helix_json(v, kEndocardiumTag + kLV, true)},
         {"rv_endocardium", helix_json(v, kEndocardiumTag + kRV, true)},
         {"epicardium", helix_json(v, kEpicardiumTag, false)}}}};

  // Files, written concurrently (independent, each whole then renamed).
  const std::string stem = (c.out / files::kVentriclesStem).string();
  std::vector<std::function<void()>> writes;
  writes.emplace_back([&] {
    write_vtu(v.mesh, stem + ".vtu",
              {scalars("transmural", v.transmural), scalars("apicobasal", v.apicobasal),
               scalars("rotational", v.rotational), scalars("ventricle", v.ventricle), scalars("phi_lv", v.phi_lv),
               scalars("phi_rv", v.phi_rv), scalars("phi_epi", v.phi_epi)},
              {vectors("fiber", v.fibre), vectors("sheet", v.sheet)});
  });
  // remove_ventricle_files (at the stage's start) left no file of an earlier run.
  const OutputParams& o = c.recipe.output;
  if (o.has("msh")) writes.emplace_back([&] { write_tet_mesh(v.mesh, stem + ".msh"); });
  if (o.has("mesh")) writes.emplace_back([&] { write_tet_mesh(v.mesh, stem + ".mesh"); });
  if (o.has("svmp"))
    writes.emplace_back([&] {
      std::vector<ModelFace> faces;
      for (size_t s = 0; s < kTags.size(); ++s) faces.push_back({files::kVentricleSurfaces[s], kTags[s]});
      write_mesh_complete(v.mesh, v.boundary_tet, faces, c.file(files::kVentriclesMeshComplete));
    });
  if (o.has("carp")) {
    writes.emplace_back([&] { write_tet_mesh(v.mesh, stem + ".elem"); });
    writes.emplace_back([&] { write_carp_fibres(v.fibre, v.sheet, c.file(files::kVentriclesLon)); });
    writes.emplace_back([&] {
      for (size_t s = 0; s < kTags.size(); ++s) {
        std::vector<std::array<int32_t, 3>> tris;
        for (size_t f = 0; f < v.mesh.boundary.size(); ++f)
          if (v.mesh.boundary_tags[f] == kTags[s]) tris.push_back(v.mesh.boundary[f]);
        if (!tris.empty()) write_carp_surface(tris, stem + "_" + files::kVentricleSurfaces[s]);
      }
    });
  }
  parallel_for(static_cast<long>(writes.size()), 1, [&](long b, long e) {
    for (long i = b; i < e; ++i) writes[static_cast<size_t>(i)]();
  });
  m.ventricles = std::move(v.mesh);
  m.fibres = std::move(v.fibre);
  m.long_axis = v.long_axis;
}

/// The report's part of the model: the ventricles' mesh and fibres from ventricles.vtu, the long
/// axis from the summary; nothing where the run made none.
void load_fibres(Model& m, StageContext& c) {
  if (!c.summary.contains("fibres") || !c.summary["fibres"].value("made", false)) return;
  const auto path = c.file(files::kVentriclesVtu);
  m.ventricles = read_vtu(path);
  const MeshArray f = read_vtu_array(path, "fiber");
  if (f.components != 3 || f.values.size() != 3 * m.ventricles.tets.size())
    throw InvalidInput(path.string() + ": the fibres do not match the mesh");
  m.fibres.resize(m.ventricles.tets.size());
  for (size_t t = 0; t < m.fibres.size(); ++t)
    m.fibres[t] = {f.values[3 * t], f.values[3 * t + 1], f.values[3 * t + 2]};
  const auto& a = c.summary["fibres"]["long_axis"];
  m.long_axis = {a[0].get<double>(), a[1].get<double>(), a[2].get<double>()};
}

}  // namespace

StageDef fibres_stage() {
  StageDef s;
  s.name = "fibres";
  s.sections = {"fibres"};
  s.run = run_fibres;
  s.load = load_fibres;
  s.not_resumable = "the wall's surface tags are not kept in wall.vtu: start at mesh";
  return s;
}

}  // namespace heartmesh::pipeline
