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
#include <string>
#include <vector>

#include "core/atomic_file.h"
#include "heartmesh/caps.h"
#include "heartmesh/error.h"
#include "heartmesh/fibres.h"
#include "heartmesh/labels.h"
#include "heartmesh/valves.h"
#include "io/text_writer.h"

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

/// VTK XML unstructured grid with the arrays in one raw appended block (binary, little-endian,
/// UInt64 block headers): ParaView and VTK read it directly, and it is written several times
/// faster than ASCII for meshes of millions of tetrahedra.
void write_vtu(const TetMesh& m, std::ostream& os, const std::vector<MeshArray>& point_data = {},
               const std::vector<MeshArray>& cell_data = {}) {
  static_assert(std::endian::native == std::endian::little, "the .vtu writer declares LittleEndian");
  const uint64_t n_pts = m.vertices.size(), n_cells = m.tets.size();
  const uint64_t b_pts = 24 * n_pts, b_conn = 32 * n_cells, b_off = 8 * n_cells, b_type = n_cells, b_lab = 4 * n_cells;
  // The appended blocks in the order written: points, cells, label, the cell arrays, the point
  // arrays; each DataArray element names its block's offset.
  uint64_t off = 0;
  const auto array = [&](const char* type, const char* name, int comps, uint64_t bytes) {
    std::string e = std::string("<DataArray type=\"") + type + "\"" +
                    (name[0] ? std::string(" Name=\"") + name + "\"" : std::string()) +
                    (comps > 1 ? " NumberOfComponents=\"" + std::to_string(comps) + "\"" : std::string()) +
                    " format=\"appended\" offset=\"" + std::to_string(off) + "\"/>\n";
    off += 8 + bytes;
    return e;
  };
  std::string body = "<Points>\n" + array("Float64", "", 3, b_pts) + "</Points>\n<Cells>\n";
  body += array("Int64", "connectivity", 1, b_conn);
  body += array("Int64", "offsets", 1, b_off);
  body += array("UInt8", "types", 1, b_type);
  body += "</Cells>\n<CellData Scalars=\"label\">\n";
  body += array("Int32", "label", 1, b_lab);
  const auto type = [](const MeshArray& a) { return a.ints.empty() ? "Float32" : "Int32"; };
  for (const MeshArray& a : cell_data) body += array(type(a), a.name.c_str(), a.components, 4 * a.size());
  body += "</CellData>\n";
  std::string points;
  if (!point_data.empty()) {
    points = "<PointData>\n";
    for (const MeshArray& a : point_data) points += array(type(a), a.name.c_str(), a.components, 4 * a.size());
    points += "</PointData>\n";
  }
  const std::string xml =
      "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" "
      "header_type=\"UInt64\">\n"
      "<UnstructuredGrid>\n<Piece NumberOfPoints=\"" +
      std::to_string(n_pts) + "\" NumberOfCells=\"" + std::to_string(n_cells) + "\">\n" + points + body +
      "</Piece>\n</UnstructuredGrid>\n<AppendedData encoding=\"raw\">\n_";
  os.write(xml.data(), static_cast<std::streamsize>(xml.size()));
  // Each block: its byte count, then the values, written through a 16 MB buffer.
  std::vector<char> buf;
  buf.reserve(1 << 24);
  const auto flush = [&] {
    os.write(buf.data(), static_cast<std::streamsize>(buf.size()));
    buf.clear();
  };
  const auto put = [&](const auto& x) {
    const char* c = reinterpret_cast<const char*>(&x);
    buf.insert(buf.end(), c, c + sizeof x);
    if (buf.size() >= (1u << 24) - 64) flush();
  };
  put(b_pts);
  for (const auto& v : m.vertices)
    for (double x : {v.x, v.y, v.z}) put(x);
  put(b_conn);
  for (const auto& t : m.tets)
    for (int32_t v : t) put(static_cast<int64_t>(v));
  put(b_off);
  for (uint64_t i = 0; i < n_cells; ++i) put(static_cast<int64_t>(4 * (i + 1)));
  put(b_type);
  for (uint64_t i = 0; i < n_cells; ++i) put(static_cast<uint8_t>(10));
  put(b_lab);
  for (uint64_t i = 0; i < n_cells; ++i) put(static_cast<int32_t>(m.tet_labels.empty() ? 0 : m.tet_labels[i]));
  for (const auto* arrays : {&cell_data, &point_data})
    for (const MeshArray& a : *arrays) {
      put(static_cast<uint64_t>(4 * a.size()));
      if (a.ints.empty())
        for (float x : a.values) put(x);
      else
        for (int32_t x : a.ints) put(x);
    }
  flush();
  const std::string tail = "\n</AppendedData>\n</VTKFile>\n";
  os.write(tail.data(), static_cast<std::streamsize>(tail.size()));
}

void write_msh(const TetMesh& m, std::ostream& stream) {
  TextWriter os(stream);
  std::map<int, std::vector<size_t>> by_label, by_tag;
  for (size_t i = 0; i < m.tets.size(); ++i) by_label[m.tet_labels.empty() ? 0 : m.tet_labels[i]].push_back(i);
  for (size_t i = 0; i < m.boundary.size(); ++i) by_tag[m.boundary_tags.empty() ? 0 : m.boundary_tags[i]].push_back(i);
  Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  for (const auto& v : m.vertices)
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], v[a]);
      hi[a] = std::max(hi[a], v[a]);
    }
  os << "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$PhysicalNames\n" << by_label.size() + by_tag.size() << "\n";
  // Physical tags: volumes use label + 1 (Gmsh tags must be > 0), surfaces use 100 + tag.
  for (const auto& [l, v] : by_label) os << "3 " << l + 1 << " \"" << region_name(l) << "\"\n";
  for (const auto& [t, v] : by_tag) os << "2 " << 100 + t << " \"" << tag_name(t) << "\"\n";
  os << "$EndPhysicalNames\n$Entities\n0 0 " << by_tag.size() << " " << by_label.size() << "\n";
  const auto box = [&] { os << lo.x << " " << lo.y << " " << lo.z << " " << hi.x << " " << hi.y << " " << hi.z; };
  int e = 1;
  for (const auto& [t, v] : by_tag) {
    os << e++ << " ";
    box();
    os << " 1 " << 100 + t << " 0\n";
  }
  e = 1;
  for (const auto& [l, v] : by_label) {
    os << e++ << " ";
    box();
    os << " 1 " << l + 1 << " 0\n";
  }
  os << "$EndEntities\n$Nodes\n1 " << m.vertices.size() << " 1 " << m.vertices.size() << "\n3 1 0 " << m.vertices.size()
     << "\n";
  for (size_t i = 0; i < m.vertices.size(); ++i) os << i + 1 << "\n";
  for (const auto& v : m.vertices) os << v.x << " " << v.y << " " << v.z << "\n";
  const size_t ne = m.tets.size() + m.boundary.size();
  os << "$EndNodes\n$Elements\n" << by_label.size() + by_tag.size() << " " << ne << " 1 " << ne << "\n";
  size_t id = 1;
  e = 1;
  for (const auto& [t, v] : by_tag) {
    os << "2 " << e++ << " 2 " << v.size() << "\n";
    for (size_t i : v)
      os << id++ << " " << m.boundary[i][0] + 1 << " " << m.boundary[i][1] + 1 << " " << m.boundary[i][2] + 1 << "\n";
  }
  e = 1;
  for (const auto& [l, v] : by_label) {
    os << "3 " << e++ << " 4 " << v.size() << "\n";
    for (size_t i : v)
      os << id++ << " " << m.tets[i][0] + 1 << " " << m.tets[i][1] + 1 << " " << m.tets[i][2] + 1 << " "
         << m.tets[i][3] + 1 << "\n";
  }
  os << "$EndElements\n";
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

void write_to(const fs::path& path, const std::function<void(std::ostream&)>& f) {
  write_atomically(path, [&](const fs::path& tmp) {
    std::ofstream os(tmp);
    if (!os) throw IoError("cannot open " + path.string() + " for writing");
    f(os);
    os.flush();
    if (!os) throw IoError("cannot write " + path.string());
  });
}

/// The XML of a .vtu written by write_tet_mesh or write_vtu, up to its raw appended data, with the
/// stream left at the data's first byte. IoError for any other file.
std::string read_vtu_header(std::istream& is, const fs::path& path) {
  const std::string not_ours = "cannot read " + path.string() + ": not a heartmesh .vtu (no raw appended data)";
  std::string xml;
  for (std::string line; std::getline(is, line);) {
    xml += line + "\n";
    if (line.find("<AppendedData encoding=\"raw\">") != std::string::npos) break;
    if (xml.size() > (1 << 16)) throw IoError(not_ours);
  }
  if (is.get() != '_') throw IoError(not_ours);
  return xml;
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

namespace {

/// The unsigned number at `at` in `s` (digits up to the next non-digit); nullopt when there is
/// none or it overflows.
std::optional<uint64_t> number_at(const std::string& s, size_t at) {
  if (at >= s.size()) return std::nullopt;
  uint64_t x = 0;
  const auto [end, ec] = std::from_chars(s.data() + at, s.data() + s.size(), x);
  if (ec != std::errc() || end == s.data() + at) return std::nullopt;
  return x;
}

}  // namespace

TetMesh read_vtu(const fs::path& path) {
  std::ifstream is(path, std::ios::binary);
  if (!is) throw IoError("cannot read " + path.string() + ": file not found");
  const auto bad = [&](const std::string& why) { return IoError("cannot read " + path.string() + ": " + why); };
  const std::string xml = read_vtu_header(is, path);
  const auto count = [&](const char* key) {
    const size_t at = xml.find(key);
    const auto n = at == std::string::npos ? std::nullopt : number_at(xml, at + std::strlen(key));
    if (!n) throw bad(std::string("not a heartmesh .vtu (no ") + key + " count)");
    return *n;
  };
  // No array is larger than the file: checked before anything is allocated for it.
  const uint64_t file_bytes = fs::file_size(path);
  const uint64_t n_pts = count("NumberOfPoints=\""), n_cells = count("NumberOfCells=\"");
  if (xml.find("header_type=\"UInt64\"") == std::string::npos ||
      xml.find("byte_order=\"LittleEndian\"") == std::string::npos)
    throw bad("not a heartmesh .vtu (header type or byte order)");
  const auto block = [&](uint64_t expect, const char* what) {
    uint64_t bytes = 0;
    is.read(reinterpret_cast<char*>(&bytes), 8);
    if (!is || bytes != expect || bytes > file_bytes) throw bad(std::string("truncated or foreign ") + what + " array");
    std::vector<char> data(bytes);
    is.read(data.data(), static_cast<std::streamsize>(bytes));
    if (!is) throw bad(std::string("truncated ") + what + " array");
    return data;
  };
  TetMesh m;
  static_assert(sizeof(Vec3) == 24, "Vec3 is three doubles");
  const auto pts = block(24 * n_pts, "points");
  m.vertices.resize(n_pts);
  std::memcpy(m.vertices.data(), pts.data(), pts.size());
  const auto conn = block(32 * n_cells, "connectivity");
  m.tets.resize(n_cells);
  for (uint64_t c = 0; c < n_cells; ++c)
    for (int k = 0; k < 4; ++k) {
      int64_t v;
      std::memcpy(&v, conn.data() + 32 * c + 8 * static_cast<size_t>(k), 8);
      if (v < 0 || static_cast<uint64_t>(v) >= n_pts) throw bad("vertex index out of range");
      m.tets[c][static_cast<size_t>(k)] = static_cast<int32_t>(v);
    }
  block(8 * n_cells, "offsets");
  const auto types = block(n_cells, "types");
  for (char t : types)
    if (t != 10) throw bad("not a tetrahedral mesh");
  const auto lab = block(4 * n_cells, "label");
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
  write_to(path, [&](std::ostream& os) { write_vtu(m, os, point_data, cell_data); });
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
  std::ifstream is(path, std::ios::binary);
  if (!is) throw IoError("cannot read " + path.string() + ": file not found");
  const auto bad = [&](const std::string& why) { return IoError("cannot read " + path.string() + ": " + why); };
  const std::string xml = read_vtu_header(is, path);
  const std::streampos start = is.tellg();
  const size_t at = xml.find("Name=\"" + name + "\"");
  if (at == std::string::npos) throw bad("no array '" + name + "'");
  const size_t open = xml.rfind("<DataArray", at), close = xml.find("/>", at);
  if (open == std::string::npos || close == std::string::npos) throw bad("array '" + name + "' is malformed");
  const std::string element = xml.substr(open, close - open);
  if (element.find("type=\"Float32\"") == std::string::npos) throw bad("array '" + name + "' is not Float32");
  MeshArray a{name, 1, {}, {}};
  if (const size_t c = element.find("NumberOfComponents=\""); c != std::string::npos) {
    const auto k = number_at(element, c + 20);
    if (!k || *k < 1 || *k > 9) throw bad("array '" + name + "' has a bad NumberOfComponents");
    a.components = static_cast<int>(*k);
  }
  const size_t o = element.find("offset=\"");
  std::optional<uint64_t> offset;
  if (o != std::string::npos) offset = number_at(element, o + 8);
  const uint64_t file_bytes = fs::file_size(path);
  if (!offset || *offset > file_bytes) throw bad("array '" + name + "' has no offset in the file");
  is.seekg(start + static_cast<std::streamoff>(*offset));
  uint64_t bytes = 0;
  is.read(reinterpret_cast<char*>(&bytes), 8);
  if (!is || bytes % 4 != 0 || bytes > file_bytes) throw bad("truncated array '" + name + "'");
  a.values.resize(bytes / 4);
  is.read(reinterpret_cast<char*>(a.values.data()), static_cast<std::streamsize>(bytes));
  if (!is) throw bad("truncated array '" + name + "'");
  return a;
}

void write_tet_mesh(const TetMesh& m, const fs::path& path) {
  if (m.tets.empty()) throw EmptyResult("refusing to write an empty tetrahedral mesh to " + path.string());
  const std::string ext = full_extension(path);
  if (ext == ".vtu") return write_to(path, [&](std::ostream& os) { write_vtu(m, os); });
  if (ext == ".msh") return write_to(path, [&](std::ostream& os) { write_msh(m, os); });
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
