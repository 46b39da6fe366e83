// Stage "mesh": isosurface stuffing (stuff.h) of the wall {0 <= g <= iso} and of the blood
// {g <= 0}, optionally both in one conforming mesh; labels from the nearest compartment.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>

#include "heartmesh/caps.h"
#include "heartmesh/error.h"
#include "heartmesh/labels.h"
#include "heartmesh/level_set.h"
#include "heartmesh/mesh_elements.h"
#include "heartmesh/mesh_io.h"
#include "heartmesh/mesh_labels.h"
#include "heartmesh/parallel.h"
#include "heartmesh/stuff.h"
#include "heartmesh/tags.h"
#include "heartmesh/valves.h"
#include "pipeline/files.h"
#include "pipeline/stage.h"

namespace heartmesh::pipeline {

namespace {

/// Volume of the tetrahedra of each label, mm³.
std::map<int, double> tet_volume_per_label(const TetMesh& m) {
  std::map<int, double> per;
  for (size_t t = 0; t < m.tets.size(); ++t) {
    const auto& T = m.tets[t];
    const Vec3& a = m.vertices[static_cast<size_t>(T[0])];
    const Vec3& b = m.vertices[static_cast<size_t>(T[1])];
    const Vec3& c = m.vertices[static_cast<size_t>(T[2])];
    const Vec3& d = m.vertices[static_cast<size_t>(T[3])];
    per[m.tet_labels[t]] += dot(b - a, cross(c - a, d - a)) / 6.0;
  }
  return per;
}

/// The quality figures every mesh reports (tet_quality).
nlohmann::json tet_quality_json(const TetMesh& m) {
  const TetQuality q = tet_quality(m);
  return {{"tetrahedra", m.tets.size()},
          {"vertices", m.vertices.size()},
          {"min_dihedral_deg", q.min_dihedral_deg},
          {"max_dihedral_deg", q.max_dihedral_deg},
          {"min_radius_ratio", q.min_radius_ratio},
          {"inverted", q.inverted},
          {"degenerate", q.degenerate},
          {"dihedral_histogram_10deg", q.dihedral_histogram},
          {"volume_ml", q.volume_mm3 / 1000.0}};
}

/// Mesh quality, and the per-label volumes against `field_mm3` (the same region integrated on
/// the distance field, interval_volume_per_label): the largest relative deviation over labels
/// holding at least 1 % of the field's volume.
nlohmann::json quality_json(const TetMesh& m, const std::array<double, 16>& field_mm3) {
  const SurfaceCheck c = check_surface(boundary_surface(m));
  nlohmann::json vol = nlohmann::json::object();
  std::array<double, 16> per{};
  for (const auto& [l, v] : tet_volume_per_label(m)) per[static_cast<size_t>(std::clamp(l, 0, 15))] += v;
  for (int l = 0; l < 16; ++l)
    if (per[static_cast<size_t>(l)] > 0) vol[std::string(label_name(l))] = per[static_cast<size_t>(l)] / 1000.0;
  nlohmann::json fvol = nlohmann::json::object();
  double ftotal = 0, worst = 0;
  for (double v : field_mm3) ftotal += v;
  for (int l = 0; l < 16; ++l) {
    const double f = field_mm3[static_cast<size_t>(l)];
    if (f > 0) fvol[std::string(label_name(l))] = f / 1000.0;
    if (f >= 0.01 * ftotal && f > 0) worst = std::max(worst, std::abs(per[static_cast<size_t>(l)] - f) / f);
  }
  nlohmann::json j = tet_quality_json(m);
  j["field_volume_ml_per_label"] = fvol;
  j["max_label_volume_deviation"] = worst;
  j["volume_ml_per_label"] = vol;
  j["boundary_closed_manifold"] = c.watertight() && c.oriented();
  j["boundary_open_edges"] = c.boundary_edges;
  j["boundary_nonmanifold_edges"] = c.nonmanifold_edges;
  return j;
}

/// A tetrahedral mesh in the recipe's formats (.vtu, and .msh, .mesh, .elem + .pts as listed), the
/// formats written concurrently (independent files, each written whole then renamed); an earlier
/// run's files of the formats not listed removed.
void write_tet_mesh_formats(const TetMesh& m, const StageContext& c, const char* stem) {
  std::vector<const char*> exts;
  for (const auto& [ext, format] : files::kTetMeshExtensions) {
    if (c.wants(format, std::string(stem) + ext)) {
      exts.push_back(ext);
    } else if (std::string(format) == "carp") {  // .elem's partner
      std::error_code ec;
      std::filesystem::remove(c.out / (std::string(stem) + ".pts"), ec);
    }
  }
  parallel_for(static_cast<long>(exts.size()), 1, [&](long b, long e) {
    for (long i = b; i < e; ++i) write_tet_mesh(m, c.out / (std::string(stem) + exts[static_cast<size_t>(i)]));
  });
}

/// Labels of the combined mesh (mesh_io.h): muscle tetrahedra as in the wall mesh, blood ones
/// kBloodLabelOffset + compartment; outer faces tagged as in the wall mesh, and the interface
/// (endocardium) appended to the boundary, tagged by compartment. Returns its quality summary.
nlohmann::json label_combined(TetMesh& m, const DistanceVolume& d) {
  nlohmann::json j = tet_quality_json(m);
  const SurfaceCheck c = check_surface(boundary_surface(m));  // the outer boundary alone
  std::vector<char> blood(m.tets.size());
  for (size_t t = 0; t < m.tets.size(); ++t) blood[t] = m.tet_labels[t] == 0;
  label_tet_mesh(m, d, true);
  for (size_t t = 0; t < m.tets.size(); ++t)
    if (blood[t])
      m.tet_labels[t] =
          static_cast<int16_t>(kBloodLabelOffset + (is_compartment(m.tet_labels[t]) ? m.tet_labels[t] : 0));
  nlohmann::json vol = nlohmann::json::object();
  for (const auto& [l, v] : tet_volume_per_label(m)) vol[std::to_string(l)] = v / 1000.0;
  for (const auto& f : m.interface) {
    const Vec3 ctr = (m.vertices[static_cast<size_t>(f[0])] + m.vertices[static_cast<size_t>(f[1])] +
                      m.vertices[static_cast<size_t>(f[2])]) /
                     3.0;
    const int16_t l = d.nearest.at_point(ctr);
    m.boundary.push_back(f);
    m.boundary_tags.push_back(static_cast<int16_t>(kEndocardiumTag + (is_compartment(l) ? l : 0)));
  }
  j["volume_ml_per_label"] = vol;
  j["interface_faces"] = m.interface.size();
  j["outer_boundary_closed_manifold"] = c.watertight() && c.oriented();
  j["outer_boundary_open_edges"] = c.boundary_edges;
  j["outer_boundary_nonmanifold_edges"] = c.nonmanifold_edges;
  return j;
}

/// Triangles of the blood mesh as one surface (the vertices they use), each set tagged.
SurfaceMesh tagged_surface(const TetMesh& blood,
                           const std::vector<std::pair<std::vector<std::array<int32_t, 3>>, int16_t>>& sets) {
  SurfaceMesh s;
  std::vector<int32_t> index(blood.vertices.size(), -1);
  for (const auto& [faces, tag] : sets)
    for (const auto& f : faces) {
      std::array<int32_t, 3> t{};
      for (size_t i = 0; i < 3; ++i) {
        int32_t& x = index[static_cast<size_t>(f[i])];
        if (x < 0) {
          x = static_cast<int32_t>(s.vertices.size());
          s.vertices.push_back(blood.vertices[static_cast<size_t>(f[i])]);
        }
        t[i] = x;
      }
      s.triangles.push_back(t);
      s.labels.push_back(tag);
    }
  return s;
}

/// The caps (caps.h) retagged kFirstCapTag + i in the blood mesh, their summary and surface.
nlohmann::json tag_caps(TetMesh& blood, const std::vector<Cap>& caps, SurfaceMesh& surface) {
  nlohmann::json list = nlohmann::json::array();
  nlohmann::json count = nlohmann::json::object();
  std::vector<std::pair<std::vector<std::array<int32_t, 3>>, int16_t>> sets;
  for (size_t i = 0; i < caps.size(); ++i) {
    const Cap& cap = caps[i];
    const auto tag = static_cast<int16_t>(kFirstCapTag + static_cast<int>(i));
    std::vector<std::array<int32_t, 3>> faces;
    for (size_t f : cap.faces) {
      blood.boundary_tags[f] = tag;
      faces.push_back(blood.boundary[f]);
    }
    sets.emplace_back(std::move(faces), tag);
    const std::string where(label_name(cap.compartment));
    list.push_back({{"tag", tag},
                    {"name", "cap_" + std::to_string(i + 1)},
                    {"compartment", where},
                    {"anatomy", cap.anatomy},
                    {"kind", cap.border ? "scan border" : "vessel cut off"},
                    {"faces", cap.faces.size()},
                    {"area_mm2", cap.area_mm2},
                    {"disc_area_mm2", cap.disc_area_mm2},
                    {"equivalent_diameter_mm", 2.0 * std::sqrt(cap.disc_area_mm2 / std::numbers::pi)},
                    {"centroid_mm", {cap.centroid.x, cap.centroid.y, cap.centroid.z}},
                    {"normal", {cap.normal.x, cap.normal.y, cap.normal.z}}});
    const std::string key = where + (cap.border ? " (scan border)" : "");
    count[key] = count.value(key, 0) + 1;
  }
  surface = tagged_surface(blood, sets);
  return {{"caps", list}, {"count", count}};
}

nlohmann::json valves_json(const std::vector<ValvePlane>& valves) {
  nlohmann::json j = nlohmann::json::object();
  for (const ValvePlane& v : valves) {
    nlohmann::json e = {{"tag", v.tag},
                        {"between", std::string(label_name(v.from)) + "|" + std::string(label_name(v.to))},
                        {"faces", v.faces.size()}};
    if (!v.faces.empty()) {
      e["disc_area_mm2"] = v.disc_area_mm2;
      e["area_mm2"] = v.area_mm2;
      const double d = 2.0 * std::sqrt(v.disc_area_mm2 / std::numbers::pi);
      const DiameterRange adult = anatomical_diameter_mm(v.tag);
      e["equivalent_diameter_mm"] = d;
      e["adult_range_mm"] = {adult.lo, adult.hi};
      e["in_adult_range"] = adult.holds(d);
      e["centroid_mm"] = {v.centroid.x, v.centroid.y, v.centroid.z};
      e["normal"] = {v.normal.x, v.normal.y, v.normal.z};
    }
    j[v.name] = e;
  }
  return j;
}

/// The blood mesh (its closed boundary tagged by compartment and cap) as a mesh-complete folder:
/// each compartment's wall ("wall_LV" ...) and each cap ("cap_3_left_pulmonary_vein_superior"
/// ...) a face, in that order.
void write_blood_mesh_complete(const TetMesh& blood, const nlohmann::json& caps, const std::filesystem::path& dir) {
  std::vector<int32_t> tet_of_face;
  const std::vector<std::array<int32_t, 3>> faces = boundary_faces(blood, &tet_of_face);
  std::vector<std::pair<std::array<int32_t, 3>, int32_t>> by_key(faces.size());
  for (size_t f = 0; f < faces.size(); ++f) {
    by_key[f] = {faces[f], tet_of_face[f]};
    std::sort(by_key[f].first.begin(), by_key[f].first.end());
  }
  std::sort(by_key.begin(), by_key.end());
  std::vector<int32_t> boundary_tet(blood.boundary.size(), 0);
  for (size_t f = 0; f < blood.boundary.size(); ++f) {
    std::array<int32_t, 3> k = blood.boundary[f];
    std::sort(k.begin(), k.end());
    const auto it = std::lower_bound(by_key.begin(), by_key.end(), std::pair{k, int32_t{-1}});
    if (it != by_key.end() && it->first == k) boundary_tet[f] = it->second;
  }
  std::vector<ModelFace> model;
  for (int16_t l = 0; l <= kPA; ++l) {
    const auto tag = static_cast<int16_t>(kEndocardiumTag + l);
    if (std::find(blood.boundary_tags.begin(), blood.boundary_tags.end(), tag) != blood.boundary_tags.end())
      model.push_back({"wall_" + (l == 0 ? std::string("unknown") : std::string(label_name(l))), tag});
  }
  if (caps.is_array())
    for (const auto& cap : caps) {
      std::string name = cap["name"].get<std::string>() + "_" + cap.value("anatomy", std::string());
      for (char& ch : name)
        if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
      while (name.find("__") != std::string::npos) name.erase(name.find("__"), 1);
      while (!name.empty() && name.back() == '_') name.pop_back();
      model.push_back({name, cap["tag"].get<int16_t>()});
    }
  write_mesh_complete(blood, boundary_tet, model, dir);
}

/// Meshes this run does not make must not survive from an earlier run into the same folder.
void remove_unmade_meshes(const MeshStageParams& p, const std::filesystem::path& out) {
  std::error_code ec;
  if (!p.blood_mesh || !p.blood_mesh_complete) std::filesystem::remove_all(out / files::kBloodMeshComplete, ec);
  if (!p.blood_mesh) {
    std::filesystem::remove(out / files::kValvesVtp, ec);
    std::filesystem::remove(out / files::kValvesPly, ec);
    std::filesystem::remove(out / files::kCapsVtp, ec);
  }
  for (const auto& [made, stem] :
       {std::pair{p.blood_mesh, files::kBloodStem}, std::pair{p.combined_mesh, files::kHeartStem},
        std::pair{p.order == 2, files::kWallOrder2Stem}, std::pair{p.hex, files::kWallHexStem}})
    if (!made)
      for (const char* ext : files::kTetMeshFiles) std::filesystem::remove(out / (std::string(stem) + ext), ec);
}

nlohmann::json quality_stats_json(const QualityStats& q) {
  return {{"min", q.min}, {"p5", q.p5}, {"median", q.median}};
}

/// The wall's other elements (recipe mesh.order, mesh.hex): 10-node tetrahedra whose boundary
/// edges follow the endocardium (g = 0) and epicardium (g = iso), and hexahedra.
void write_other_elements(const TetMesh& wall, const DistanceVolume& dv, const MeshStageParams& p, StageContext& c) {
  const auto write = [&](const CellMesh& mesh, const char* stem) {
    write_cell_mesh(mesh, c.out / (std::string(stem) + ".vtu"));
    if (c.wants("msh", std::string(stem) + ".msh")) write_cell_mesh(mesh, c.out / (std::string(stem) + ".msh"));
  };
  if (p.order == 2) {
    // A boundary mid-edge node goes onto its face's level set, unless the Newton steps fail or
    // move it by more than half a lattice spacing (a face on neither surface: left straight).
    const auto to_surface = [&](const Vec3& x, int16_t tag) -> std::optional<Vec3> {
      double level = 0;
      if (tag == kEpicardiumTag)
        level = dv.iso;
      else if (!(tag > kEndocardiumTag && tag <= kEndocardiumTag + kPA))
        return std::nullopt;
      const auto y = newton_to_level(dv.g, level, x);
      if (!y || norm(*y - x) > 0.5 * p.lattice_mm) return std::nullopt;
      return y;
    };
    QuadraticStats st;
    const CellMesh q = quadratic_tets(wall, to_surface, &st);
    write(q, files::kWallOrder2Stem);
    c.summary["mesh"]["wall_order2"] = {{"tetrahedra", q.cell_count()},
                                        {"nodes", q.vertices.size()},
                                        {"curved_edges", st.curved_edges},
                                        {"straightened_tetrahedra", st.straightened_tets},
                                        {"jacobian_ratio", quality_stats_json(st.jacobian_ratio)}};
  }
  if (p.hex) {
    QualityStats sj;
    const CellMesh h = hexes_from_tets(wall, &sj);
    write(h, files::kWallHexStem);
    c.summary["mesh"]["wall_hex"] = {{"hexahedra", h.cell_count()},
                                     {"nodes", h.vertices.size()},
                                     {"quadrilaterals", h.face_tags.size()},
                                     {"scaled_jacobian", quality_stats_json(sj)}};
  }
}

void run_mesh(Model& m, StageContext& c) {
  const MeshStageParams& p = c.recipe.mesh;
  const StuffParams sp = p.stuff();
  const DistanceVolume& dv = m.distance;
  m.wall = stuff(interval_field(grid_field(dv.g), 0.0, dv.iso), sp);
  label_tet_mesh(m.wall, dv, true);
  // The wall's files and quality are written while the blood is stuffed (largely serial
  // formatting and I/O beside a parallel stage; independent files, each written whole).
  TetMesh blood;
  nlohmann::json wall_quality;
  parallel_invoke(
      [&] {
        write_tet_mesh_formats(m.wall, c, files::kWallStem);
        const SurfaceMesh wall_boundary = boundary_surface(m.wall);
        if (c.wants("vtp", files::kWallBoundaryVtp)) write_surface(wall_boundary, c.file(files::kWallBoundaryVtp));
        if (c.wants("stl", files::kWallBoundaryStl)) write_surface(wall_boundary, c.file(files::kWallBoundaryStl));
        wall_quality = quality_json(m.wall, interval_volume_per_label(dv, 0.0, dv.iso));
      },
      [&] {
        if (!p.blood_mesh) return;
        blood = stuff(grid_field(dv.g), sp);
        label_tet_mesh(blood, dv, false);
      });
  c.summary["mesh"]["wall"] = wall_quality;
  nlohmann::json caps_json = nullptr;
  if (p.blood_mesh) {
    nlohmann::json blood_quality;
    std::vector<ValvePlane> valves;
    parallel_invoke(
        [&] {
          blood_quality =
              quality_json(blood, interval_volume_per_label(dv, -std::numeric_limits<double>::infinity(), 0.0));
        },
        [&] { valves = valve_planes(blood); });
    // The caps, on the closed boundary (before the valve planes join it).
    const Grid& grid = c.input.grid;
    const double voxel = std::max({grid.spacing.x, grid.spacing.y, grid.spacing.z});
    SurfaceMesh caps_surface;
    // A run without cut vessels (or an earlier run's files without them) has the border's caps only.
    std::vector<Cap> caps = blood_caps(blood, grid, m.cut_labels.data.empty() ? nullptr : &m.cut_labels, voxel);
    double root_mm = 0;  // the aortic valve plane's diameter
    for (const ValvePlane& v : valves)
      if (v.tag == kAorticTag && v.disc_area_mm2 > 0) root_mm = 2.0 * std::sqrt(v.disc_area_mm2 / std::numbers::pi);
    name_caps(caps, blood, root_mm);
    caps_json = tag_caps(blood, caps, caps_surface);
    if (p.blood_mesh_complete) write_blood_mesh_complete(blood, caps_json["caps"], c.file(files::kBloodMeshComplete));
    // The valve planes join the boundary's tagged triangles (interior faces, as the combined
    // mesh's endocardium), so each is a physical group of blood.msh and a triangle set of
    // blood.mesh; the quality above is of the closed boundary alone.
    std::vector<std::pair<std::vector<std::array<int32_t, 3>>, int16_t>> planes;
    for (const ValvePlane& v : valves) {
      planes.emplace_back(v.faces, v.tag);
      for (const auto& f : v.faces) {
        blood.boundary.push_back(f);
        blood.boundary_tags.push_back(v.tag);
      }
    }
    write_tet_mesh_formats(blood, c, files::kBloodStem);
    c.summary["mesh"]["blood"] = blood_quality;
    c.summary["valves"] = valves_json(valves);
    c.summary["caps"] = caps_json;
    m.valves = tagged_surface(blood, planes);
    if (c.wants("vtp", files::kValvesVtp)) write_surface(m.valves, c.file(files::kValvesVtp));
    write_surface(m.valves, c.file(files::kValvesPly));
    std::error_code ec;
    std::filesystem::remove(c.file(files::kCapsVtp), ec);
    if (!caps_surface.triangles.empty() && c.wants("vtp", files::kCapsVtp))
      write_surface(caps_surface, c.file(files::kCapsVtp));
  }
  write_json(tag_table(caps_json.is_null() ? nlohmann::json() : caps_json["caps"]), c.file(files::kTagTable));
  remove_unmade_meshes(p, c.out);
  if (p.combined_mesh) {
    TetMesh heart = stuff_regions(grid_field(dv.g), 0.0, dv.iso, sp);
    c.summary["mesh"]["combined"] = label_combined(heart, dv);
    write_tet_mesh_formats(heart, c, files::kHeartStem);
  }
  write_other_elements(m.wall, dv, p, c);
}

}  // namespace

StageDef mesh_stage() {
  StageDef s;
  s.name = "mesh";
  s.sections = {"mesh"};
  s.run = run_mesh;
  s.load = [](Model& m, StageContext& c) {
    m.wall = read_vtu(c.file(files::kWallVtu));
    if (std::filesystem::exists(c.file(files::kValvesPly))) m.valves = read_surface(c.file(files::kValvesPly));
  };
  s.kept = {files::kWallVtu};
  return s;
}

}  // namespace heartmesh::pipeline
