#include "heartmesh/mesh_io.h"
#include "heartmesh/tags.h"

#include <algorithm>
#include <bit>
#include <charconv>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <vector>

#include "core/atomic_file.h"
#include "heartmesh/caps.h"
#include "heartmesh/error.h"
#include "heartmesh/fibres.h"
#include "heartmesh/labels.h"
#include "heartmesh/valves.h"
#include "io/text_writer.h"
#include "io/vtk_xml.h"

namespace heartmesh {
namespace fs = std::filesystem;
namespace {

std::string region_name(int l) {
  if (l >= kBloodLabelOffset && l <= kBloodLabelOffset + kPA)
    return l == kBloodLabelOffset ? "blood" : "blood_" + std::string(label_name(l - kBloodLabelOffset));
  return std::string(label_name(l));
}
std::string tag_name(int t) {
  if (t == kEpicardiumTag) return "epicardium";
  if (t == kBaseTag) return "base";
  if (t == kRvSeptumTag) return "rv_septum";
  if (t >= kFirstCapTag) return "cap_" + std::to_string(t - kFirstCapTag + 1);
  if (std::string v = valve_tag_name(static_cast<int16_t>(t)); !v.empty()) return v;
  if (t > kEndocardiumTag && t < kEndocardiumTag + 10)
    return "endocardium_" + std::string(label_name(t - kEndocardiumTag));
  return "boundary_" + std::to_string(t);
}

/// The cells of a mesh as the writers take them: `nodes` vertex ids per cell (flat), the boundary
/// faces as `face_nodes` ids each, labels and tags (empty: all 0), and each kind's type numbers.
struct Cells {
  const std::vector<Vec3>& vertices;
  std::span<const int32_t> cells;
  int nodes;
  const std::vector<int16_t>& labels;
  std::span<const int32_t> faces;
  int face_nodes;
  const std::vector<int16_t>& tags;
  uint8_t vtk_type;
  int gmsh_cell_type, gmsh_face_type;
  /// Gmsh's position of each of a cell's nodes in `cells` (empty: the same order).
  std::vector<int> gmsh_order;
  size_t cell_count() const { return cells.size() / static_cast<size_t>(nodes); }
  size_t face_count() const { return face_nodes > 0 ? faces.size() / static_cast<size_t>(face_nodes) : 0; }
};

Cells tet_cells(const TetMesh& m) {
  return {m.vertices,
          std::span<const int32_t>(m.tets.data()->data(), 4 * m.tets.size()),
          4,
          m.tet_labels,
          std::span<const int32_t>(m.boundary.empty() ? nullptr : m.boundary.data()->data(), 3 * m.boundary.size()),
          3,
          m.boundary_tags,
          10,
          4,
          2,
          {}};
}

/// VTK XML unstructured grid, its arrays compressed in one appended block (io/vtk_xml.h):
/// points (Float64), Int32 connectivity, Int64 offsets, the cells' "label", then the cell and
/// point arrays.
void write_vtu(const Cells& m, std::ostream& os, const std::vector<MeshArray>& point_data = {},
               const std::vector<MeshArray>& cell_data = {}) {
  static_assert(sizeof(Vec3) == 24, "packed points");
  const size_t n_cells = m.cell_count();
  vtkxml::AppendedArrays data;
  std::string body = "<Points>\n" + data.add("Float64", "", 3, vtkxml::bytes_of(m.vertices)) + "</Points>\n<Cells>\n";
  body += data.add("Int32", "connectivity", 1, std::as_bytes(m.cells));
  const std::vector<int64_t> offsets = vtkxml::uniform_offsets(n_cells, m.nodes);
  body += data.add("Int64", "offsets", 1, vtkxml::bytes_of(offsets));
  body += data.add("UInt8", "types", 1, vtkxml::bytes_of(std::vector<uint8_t>(n_cells, m.vtk_type)));
  body += "</Cells>\n<CellData Scalars=\"label\">\n";
  std::vector<int32_t> labels(n_cells, 0);
  if (!m.labels.empty()) std::copy(m.labels.begin(), m.labels.end(), labels.begin());
  body += data.add("Int32", "label", 1, vtkxml::bytes_of(labels));
  const auto add = [&](const MeshArray& a) {
    return a.ints.empty() ? data.add("Float32", a.name, a.components, vtkxml::bytes_of(a.values))
                          : data.add("Int32", a.name, a.components, vtkxml::bytes_of(a.ints));
  };
  for (const MeshArray& a : cell_data) body += add(a);
  body += "</CellData>\n";
  std::string points;
  if (!point_data.empty()) {
    points = "<PointData>\n";
    for (const MeshArray& a : point_data) points += add(a);
    points += "</PointData>\n";
  }
  data.write(os, vtkxml::file_open("UnstructuredGrid") + "<UnstructuredGrid>\n<Piece NumberOfPoints=\"" +
                     std::to_string(m.vertices.size()) + "\" NumberOfCells=\"" + std::to_string(n_cells) + "\">\n" +
                     points + body + "</Piece>\n</UnstructuredGrid>\n");
}

/// Gmsh 4.1 binary: one volume entity per cell label and one surface entity per boundary tag,
/// each its own physical group (volumes label + 1, since Gmsh tags must be > 0; surfaces 100 +
/// tag); the nodes in the first volume entity. Sizes are size_t, tags int, as the format says.
void write_msh(const Cells& m, std::ostream& os) {
  std::map<int, std::vector<size_t>> by_label, by_tag;
  for (size_t i = 0; i < m.cell_count(); ++i) by_label[m.labels.empty() ? 0 : m.labels[i]].push_back(i);
  for (size_t i = 0; i < m.face_count(); ++i) by_tag[m.tags.empty() ? 0 : m.tags[i]].push_back(i);
  Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  for (const auto& v : m.vertices)
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], v[a]);
      hi[a] = std::max(hi[a], v[a]);
    }
  std::string text = "$MeshFormat\n4.1 1 8\n";
  std::vector<char> buf;
  buf.reserve(1 << 24);
  const auto flush = [&] {
    os.write(buf.data(), static_cast<std::streamsize>(buf.size()));
    buf.clear();
  };
  const auto raw = [&](const std::string& s) {
    buf.insert(buf.end(), s.begin(), s.end());
    if (buf.size() >= (1u << 24) - 4096) flush();
  };
  const auto put = [&](auto x) {
    const char* c = reinterpret_cast<const char*>(&x);
    buf.insert(buf.end(), c, c + sizeof x);
    if (buf.size() >= (1u << 24) - 64) flush();
  };
  const auto size = [&](size_t n) { put(static_cast<uint64_t>(n)); };
  const auto tag = [&](int t) { put(static_cast<int32_t>(t)); };
  raw(text);
  tag(1);  // the endianness check
  text = "\n$EndMeshFormat\n$PhysicalNames\n" + std::to_string(by_label.size() + by_tag.size()) + "\n";
  for (const auto& [l, v] : by_label) text += "3 " + std::to_string(l + 1) + " \"" + region_name(l) + "\"\n";
  for (const auto& [t, v] : by_tag) text += "2 " + std::to_string(100 + t) + " \"" + tag_name(t) + "\"\n";
  raw(text + "$EndPhysicalNames\n$Entities\n");
  for (size_t n : {size_t{0}, size_t{0}, by_tag.size(), by_label.size()}) size(n);
  const auto entity = [&](int e, int physical) {
    tag(e);
    for (const Vec3* p : {&lo, &hi})
      for (int a = 0; a < 3; ++a) put((*p)[a]);
    size(1);
    tag(physical);
    size(0);  // no bounding entities
  };
  int e = 1;
  for (const auto& [t, v] : by_tag) entity(e++, 100 + t);
  e = 1;
  for (const auto& [l, v] : by_label) entity(e++, l + 1);
  raw("\n$EndEntities\n$Nodes\n");
  const size_t nv = m.vertices.size();
  for (size_t n : {size_t{1}, nv, size_t{1}, nv}) size(n);
  for (int x : {3, 1, 0}) tag(x);
  size(nv);
  for (size_t i = 0; i < nv; ++i) size(i + 1);
  for (const auto& v : m.vertices)
    for (double x : {v.x, v.y, v.z}) put(x);
  raw("\n$EndNodes\n$Elements\n");
  const size_t ne = m.cell_count() + m.face_count();
  for (size_t n : {by_label.size() + by_tag.size(), ne, size_t{1}, ne}) size(n);
  size_t id = 1;
  e = 1;
  for (const auto& [t, v] : by_tag) {
    for (int x : {2, e++, m.gmsh_face_type}) tag(x);
    size(v.size());
    for (size_t i : v) {
      size(id++);
      for (int c = 0; c < m.face_nodes; ++c)
        size(static_cast<size_t>(m.faces[i * static_cast<size_t>(m.face_nodes) + static_cast<size_t>(c)]) + 1);
    }
  }
  e = 1;
  for (const auto& [l, v] : by_label) {
    for (int x : {3, e++, m.gmsh_cell_type}) tag(x);
    size(v.size());
    for (size_t i : v) {
      size(id++);
      for (int c = 0; c < m.nodes; ++c) {
        const int at = m.gmsh_order.empty() ? c : m.gmsh_order[static_cast<size_t>(c)];
        size(static_cast<size_t>(m.cells[i * static_cast<size_t>(m.nodes) + static_cast<size_t>(at)]) + 1);
      }
    }
  }
  raw("\n$EndElements\n");
  flush();
}

void write_medit(const TetMesh& m, std::ostream& stream) {
  TextWriter os(stream);
  os << "MeshVersionFormatted 2\nDimension 3\nVertices\n" << m.vertices.size() << "\n";
  for (const auto& v : m.vertices) os << v.x << " " << v.y << " " << v.z << " 0\n";
  os << "Triangles\n" << m.boundary.size() << "\n";
  for (size_t i = 0; i < m.boundary.size(); ++i)
    os << m.boundary[i][0] + 1 << " " << m.boundary[i][1] + 1 << " " << m.boundary[i][2] + 1 << " "
       << (m.boundary_tags.empty() ? 0 : m.boundary_tags[i]) << "\n";
  os << "Tetrahedra\n" << m.tets.size() << "\n";
  for (size_t i = 0; i < m.tets.size(); ++i)
    os << m.tets[i][0] + 1 << " " << m.tets[i][1] + 1 << " " << m.tets[i][2] + 1 << " " << m.tets[i][3] + 1 << " "
       << (m.tet_labels.empty() ? 0 : m.tet_labels[i]) << "\n";
  os << "End\n";
}

void write_to(const fs::path& path, const std::function<void(std::ostream&)>& f, bool binary = false) {
  write_atomically(path, [&](const fs::path& tmp) {
    std::ofstream os(tmp, binary ? std::ios::binary | std::ios::out : std::ios::out);
    if (!os) throw IoError("cannot open " + path.string() + " for writing");
    f(os);
    os.flush();
    if (!os) throw IoError("cannot write " + path.string());
  });
}

}  // namespace

nlohmann::json tag_table(const nlohmann::json& caps) {
  using J = nlohmann::json;
  J volumes = J::array(), surfaces = J::array();
  const auto volume = [&](int l, const std::string& meaning, J files) {
    volumes.push_back({{"label", l},
                       {"name", region_name(l)},
                       {"gmsh_physical", l + 1},
                       {"meaning", meaning},
                       {"files", std::move(files)}});
  };
  const auto surface = [&](int t, const std::string& meaning, J files) {
    surfaces.push_back({{"tag", t},
                        {"name", tag_name(t)},
                        {"gmsh_physical", 100 + t},
                        {"meaning", meaning},
                        {"files", std::move(files)}});
  };
  for (int l = kLV; l <= kPA; ++l) {
    const std::string c(label_name(l));
    std::string meaning = "muscle wall whose nearest blood is the " + c;
    meaning += "'s (in blood.*: the " + c + "'s blood)";
    volume(l, meaning, l == kLV || l == kRV ? J{"wall", "blood", "heart", "ventricles"} : J{"wall", "blood", "heart"});
  }
  volume(kMyocardium, "muscle wall with no compartment nearby", {"wall", "heart"});
  volume(kBloodLabelOffset, "blood of no compartment (combined mesh)", {"heart"});
  for (int l = kLV; l <= kPA; ++l)
    volume(kBloodLabelOffset + l, "the " + std::string(label_name(l)) + "'s blood (combined mesh)", {"heart"});
  surface(kEndocardiumTag, "endocardium whose compartment is unknown", {"wall", "blood", "heart"});
  for (int l = kLV; l <= kPA; ++l)
    surface(kEndocardiumTag + l, "the " + std::string(label_name(l)) + "'s endocardium (inner wall)",
            l == kLV || l == kRV ? J{"wall", "blood", "heart", "ventricles"} : J{"wall", "blood", "heart"});
  surface(kEpicardiumTag, "epicardium (outer wall)", {"wall", "heart", "ventricles"});
  const std::array<const char*, 4> between = {"LA|LV", "RA|RV", "LV|AO", "RV|PA"};
  const std::array<int16_t, 4> planes = {kMitralTag, kTricuspidTag, kAorticTag, kPulmonaryTag};
  for (size_t k = 0; k < 4; ++k)
    surface(planes[k], std::string("valve plane between the ") + between[k] + " blood (interior faces)",
            {"blood", "valves.vtp"});
  const std::array<const char*, 4> annuli = {"the LV's wall against the LA's", "the RV's wall against the RA's",
                                             "the LV's wall against the aorta's",
                                             "the RV's wall against the pulmonary artery's"};
  for (size_t k = 0; k < 4; ++k) surface(planes[k] + 10, std::string("annulus: ") + annuli[k], {"ventricles"});
  surface(kRvSeptumTag, "the RV endocardium's septal part (a ray into the wall meets the LV endocardium first)",
          {"ventricles"});
  surface(kBaseTag, "the ventricles' base elsewhere (a cut, or a wall no valve of the ventricle opens to)",
          {"ventricles"});
  if (caps.is_array())
    for (const auto& c : caps)
      surface(c["tag"].get<int>(),
              "inlet or outlet of the " + c["compartment"].get<std::string>() +
                  "'s blood: " + c.value("anatomy", std::string()) + ", " + c["kind"].get<std::string>(),
              {"blood", "caps.vtp"});
  return {{"volumes", volumes}, {"surfaces", surfaces}};
}

TetMesh read_vtu(const fs::path& path) {
  vtkxml::Reader r(path);
  const auto bad = [&](const std::string& why) { return IoError("cannot read " + path.string() + ": " + why); };
  if (r.xml().find("<VTKFile type=\"UnstructuredGrid\"") == std::string::npos) throw bad("not an unstructured grid");
  const uint64_t n_pts = r.count("NumberOfPoints=\""), n_cells = r.count("NumberOfCells=\"");
  std::string t;
  int k = 0;
  const auto checked = [&](const std::string& name, const char* type, int comps, uint64_t per) {
    // The size is checked against the counts before the blocks are read.
    auto a = r.named(name, &t, &k, per);
    if (t != type || k != comps)
      throw bad("array '" + (name.empty() ? std::string("points") : name) + "' is not that of a heartmesh .vtu");
    return a;
  };
  if (n_pts > (uint64_t{1} << 31) || n_cells > (uint64_t{1} << 31)) throw bad("too many points or cells");
  TetMesh m;
  const auto pts = checked("", "Float64", 3, 24 * n_pts);
  m.vertices.resize(n_pts);
  std::memcpy(m.vertices.data(), pts.data(), pts.size());
  const auto conn = checked("connectivity", "Int32", 1, 16 * n_cells);
  m.tets.resize(n_cells);
  std::memcpy(m.tets.data(), conn.data(), conn.size());
  for (const auto& tet : m.tets)
    for (int32_t v : tet)
      if (v < 0 || static_cast<uint64_t>(v) >= n_pts) throw bad("vertex index out of range");
  for (std::byte b : checked("types", "UInt8", 1, n_cells))
    if (b != std::byte{10}) throw bad("not a tetrahedral mesh");
  const auto lab = checked("label", "Int32", 1, 4 * n_cells);
  m.tet_labels.resize(n_cells);
  for (uint64_t c = 0; c < n_cells; ++c) {
    int32_t l;
    std::memcpy(&l, lab.data() + 4 * c, 4);
    m.tet_labels[c] = static_cast<int16_t>(l);
  }
  return m;
}

void write_vtu(const TetMesh& m, const fs::path& path, const std::vector<MeshArray>& point_data,
               const std::vector<MeshArray>& cell_data) {
  if (m.tets.empty()) throw EmptyResult("refusing to write an empty tetrahedral mesh to " + path.string());
  for (const MeshArray& a : point_data)
    if (a.size() != static_cast<size_t>(a.components) * m.vertices.size())
      throw InvalidParameter("point array '" + a.name + "' does not match the mesh's points");
  for (const MeshArray& a : cell_data)
    if (a.size() != static_cast<size_t>(a.components) * m.tets.size())
      throw InvalidParameter("cell array '" + a.name + "' does not match the mesh's cells");
  write_to(
      path, [&](std::ostream& os) { write_vtu(tet_cells(m), os, point_data, cell_data); }, true);
}

void write_carp_fibres(const std::vector<Vec3>& fibre, const std::vector<Vec3>& sheet, const fs::path& path) {
  if (fibre.size() != sheet.size()) throw InvalidParameter("fibre and sheet counts differ");
  write_to(path, [&](std::ostream& stream) {
    TextWriter os(stream);
    os << "2\n";
    // Single precision (the shortest text that reads back as the same float): unit vectors
    // need no more, and the file is half the size.
    const auto put = [&](const Vec3& v) {
      os << static_cast<float>(v.x) << " " << static_cast<float>(v.y) << " " << static_cast<float>(v.z);
    };
    for (size_t i = 0; i < fibre.size(); ++i) {
      put(fibre[i]);
      os << " ";
      put(sheet[i]);
      os << "\n";
    }
  });
}

void write_carp_surface(const std::vector<std::array<int32_t, 3>>& triangles, const fs::path& stem) {
  write_to(fs::path(stem).concat(".surf"), [&](std::ostream& stream) {
    TextWriter os(stream);
    os << triangles.size() << "\n";
    for (const auto& t : triangles) os << "Tr " << t[0] << " " << t[1] << " " << t[2] << "\n";
  });
  std::vector<int32_t> v;
  for (const auto& t : triangles) v.insert(v.end(), t.begin(), t.end());
  std::sort(v.begin(), v.end());
  v.erase(std::unique(v.begin(), v.end()), v.end());
  write_to(fs::path(stem).concat(".vtx"), [&](std::ostream& stream) {
    TextWriter os(stream);
    os << v.size() << "\nintra\n";
    for (int32_t x : v) os << x << "\n";
  });
}

MeshArray read_vtu_array(const fs::path& path, const std::string& name) {
  vtkxml::Reader r(path);
  std::string type;
  MeshArray a{name, 1, {}, {}};
  const auto bytes = r.named(name, &type, &a.components);
  if (type != "Float32" || bytes.size() % 4 != 0)
    throw IoError("cannot read " + path.string() + ": array '" + name + "' is not Float32");
  a.values.resize(bytes.size() / 4);
  std::memcpy(a.values.data(), bytes.data(), bytes.size());
  return a;
}

void write_cell_mesh(const CellMesh& m, const fs::path& path) {
  if (m.cells.empty()) throw EmptyResult("refusing to write an empty mesh to " + path.string());
  const bool hex = m.kind == CellMesh::Kind::kHex;
  // Gmsh's 10-node tetrahedron has the mid-edge nodes of edges 23 and 13 where VTK has 13 and 23.
  const Cells c{m.vertices,
                m.cells,
                m.nodes(),
                m.cell_labels,
                m.faces,
                m.face_nodes(),
                m.face_tags,
                static_cast<uint8_t>(hex ? 12 : 24),
                hex ? 5 : 11,
                hex ? 3 : 9,
                hex ? std::vector<int>{} : std::vector<int>{0, 1, 2, 3, 4, 5, 6, 7, 9, 8}};
  const std::string ext = full_extension(path);
  if (ext == ".vtu")
    return write_to(
        path, [&](std::ostream& os) { write_vtu(c, os); }, true);
  if (ext == ".msh")
    return write_to(
        path, [&](std::ostream& os) { write_msh(c, os); }, true);
  throw IoError("unknown mesh format '" + ext + "' for " + path.string() + " (use .vtu or .msh)");
}

void write_tet_mesh(const TetMesh& m, const fs::path& path) {
  if (m.tets.empty()) throw EmptyResult("refusing to write an empty tetrahedral mesh to " + path.string());
  const std::string ext = full_extension(path);
  if (ext == ".vtu")
    return write_to(
        path, [&](std::ostream& os) { write_vtu(tet_cells(m), os); }, true);
  if (ext == ".msh")
    return write_to(
        path, [&](std::ostream& os) { write_msh(tet_cells(m), os); }, true);
  if (ext == ".mesh") return write_to(path, [&](std::ostream& os) { write_medit(m, os); });
  if (ext == ".elem" || ext == ".pts") {
    const fs::path base = fs::path(path).replace_extension("");
    write_to(fs::path(base).concat(".pts"), [&](std::ostream& stream) {
      TextWriter os(stream);
      os << m.vertices.size() << "\n";
      for (const auto& v : m.vertices) os << 1000 * v.x << " " << 1000 * v.y << " " << 1000 * v.z << "\n";
    });
    write_to(fs::path(base).concat(".elem"), [&](std::ostream& stream) {
      TextWriter os(stream);
      os << m.tets.size() << "\n";
      for (size_t i = 0; i < m.tets.size(); ++i)
        os << "Tt " << m.tets[i][0] << " " << m.tets[i][1] << " " << m.tets[i][2] << " " << m.tets[i][3] << " "
           << (m.tet_labels.empty() ? 0 : m.tet_labels[i]) << "\n";
    });
    return;
  }
  throw IoError("unknown tetrahedral mesh format '" + ext + "' for " + path.string() +
                " (use .vtu, .msh, .mesh or .elem)");
}

}  // namespace heartmesh
