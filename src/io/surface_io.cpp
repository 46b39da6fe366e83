// Surface files: PLY (binary little-endian), OFF, STL (binary), OBJ, VTK XML PolyData.
#include <charconv>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

#include "core/atomic_file.h"
#include "heartmesh/error.h"
#include "heartmesh/surface.h"
#include "io/vtk_xml.h"

namespace heartmesh {
namespace fs = std::filesystem;
namespace {

template <class T>
void put(std::ostream& os, T x) {
  os.write(reinterpret_cast<const char*>(&x), sizeof x);
}

void write_ply(const SurfaceMesh& m, std::ostream& os) {
  const bool normals = m.normals.size() == m.vertices.size() && !m.normals.empty();
  const bool labels = m.labels.size() == m.triangles.size() && !m.labels.empty();
  os << "ply\nformat binary_little_endian 1.0\ncomment heartmesh, mm, patient LPS\n";
  os << "element vertex " << m.vertices.size() << "\nproperty double x\nproperty double y\nproperty double z\n";
  if (normals) os << "property float nx\nproperty float ny\nproperty float nz\n";
  os << "element face " << m.triangles.size() << "\nproperty list uchar int vertex_indices\n";
  if (labels) os << "property int label\n";
  os << "end_header\n";
  for (size_t i = 0; i < m.vertices.size(); ++i) {
    for (int a = 0; a < 3; ++a) put<double>(os, m.vertices[i][a]);
    if (normals)
      for (int a = 0; a < 3; ++a) put<float>(os, static_cast<float>(m.normals[i][a]));
  }
  for (size_t i = 0; i < m.triangles.size(); ++i) {
    put<uint8_t>(os, 3);
    for (int s = 0; s < 3; ++s) put<int32_t>(os, m.triangles[i][static_cast<size_t>(s)]);
    if (labels) put<int32_t>(os, m.labels[i]);
  }
}

void write_off(const SurfaceMesh& m, std::ostream& os) {
  os.precision(10);
  os << "OFF\n" << m.vertices.size() << " " << m.triangles.size() << " 0\n";
  for (const auto& v : m.vertices) os << v.x << " " << v.y << " " << v.z << "\n";
  for (const auto& t : m.triangles) os << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
}

void write_obj(const SurfaceMesh& m, std::ostream& os) {
  os.precision(10);
  os << "# heartmesh surface, mm, patient LPS\n";
  for (const auto& v : m.vertices) os << "v " << v.x << " " << v.y << " " << v.z << "\n";
  if (m.normals.size() == m.vertices.size())
    for (const auto& n : m.normals) os << "vn " << n.x << " " << n.y << " " << n.z << "\n";
  const bool vn = m.normals.size() == m.vertices.size() && !m.normals.empty();
  for (const auto& t : m.triangles) {
    os << "f";
    for (int s = 0; s < 3; ++s) {
      os << " " << t[static_cast<size_t>(s)] + 1;
      if (vn) os << "//" << t[static_cast<size_t>(s)] + 1;
    }
    os << "\n";
  }
}

void write_stl(const SurfaceMesh& m, std::ostream& os) {
  char header[80] = "heartmesh binary STL, mm, patient LPS";
  os.write(header, 80);
  put<uint32_t>(os, static_cast<uint32_t>(m.triangles.size()));
  for (const auto& t : m.triangles) {
    const Vec3 &a = m.vertices[static_cast<size_t>(t[0])], &b = m.vertices[static_cast<size_t>(t[1])],
               &c = m.vertices[static_cast<size_t>(t[2])];
    const Vec3 n = normalized(cross(b - a, c - a));
    for (const Vec3& p : {n, a, b, c})
      for (int k = 0; k < 3; ++k) put<float>(os, static_cast<float>(p[k]));
    put<uint16_t>(os, 0);
  }
}

/// VTK XML PolyData, its arrays compressed (io/vtk_xml.h): points, the normals (Float32) and
/// the "label" cell array where the mesh has them.
void write_vtp(const SurfaceMesh& m, std::ostream& os) {
  vtkxml::AppendedArrays data;
  const size_t nt = m.triangles.size();
  std::string body = "<Points>\n" + data.add("Float64", "", 3, vtkxml::bytes_of(m.vertices)) + "</Points>\n";
  if (m.normals.size() == m.vertices.size() && !m.normals.empty()) {
    std::vector<float> n;
    n.reserve(3 * m.normals.size());
    for (const Vec3& v : m.normals)
      for (int k = 0; k < 3; ++k) n.push_back(static_cast<float>(v[k]));
    body +=
        "<PointData Normals=\"Normals\">\n" + data.add("Float32", "Normals", 3, vtkxml::bytes_of(n)) + "</PointData>\n";
  }
  if (m.labels.size() == nt && !m.labels.empty()) {
    body +=
        "<CellData Scalars=\"label\">\n" + data.add("Int32", "label", 1, vtkxml::bytes_of(m.labels)) + "</CellData>\n";
  }
  body += "<Polys>\n" + data.add("Int32", "connectivity", 1, vtkxml::bytes_of(m.triangles));
  const std::vector<int64_t> offsets = vtkxml::uniform_offsets(nt, 3);
  body += data.add("Int64", "offsets", 1, vtkxml::bytes_of(offsets)) + "</Polys>\n";
  data.write(os, vtkxml::file_open("PolyData") + "<PolyData>\n<Piece NumberOfPoints=\"" +
                     std::to_string(m.vertices.size()) + "\" NumberOfPolys=\"" + std::to_string(nt) + "\">\n" + body +
                     "</Piece>\n</PolyData>\n");
}

[[noreturn]] void corrupt(const fs::path& p, const std::string& why) {
  throw IoError("cannot read surface " + p.string() + ": " + why);
}

/// Refuses element counts that the file cannot hold (every vertex and face takes at least a
/// byte), before anything is allocated for them.
void check_counts(const fs::path& p, int64_t nv, int64_t nf) {
  const auto size = static_cast<int64_t>(fs::file_size(p));
  if (nv < 0 || nf < 0 || nv > size || nf > size || nv + nf > size)
    corrupt(p, "the header's counts (" + std::to_string(nv) + " vertices, " + std::to_string(nf) +
                   " faces) do not fit the file's " + std::to_string(size) + " bytes");
}

SurfaceMesh read_ply(const fs::path& p, std::istream& is) {
  std::string line;
  std::getline(is, line);
  if (line != "ply") corrupt(p, "not a PLY file");
  bool binary = false;
  int64_t nv = -1, nf = -1;
  std::vector<std::string> vprops;
  std::vector<std::string> fprops;  // type names after the list
  std::string current;
  while (std::getline(is, line)) {
    std::istringstream ls(line);
    std::string w;
    ls >> w;
    if (w == "format") {
      std::string f;
      ls >> f;
      if (f == "binary_little_endian")
        binary = true;
      else if (f != "ascii")
        corrupt(p, "unsupported PLY format " + f);
    } else if (w == "element") {
      ls >> current;
      if (current == "vertex")
        ls >> nv;
      else if (current == "face")
        ls >> nf;
    } else if (w == "property") {
      std::string type, name;
      ls >> type;
      if (type == "list") {
        std::string ct, it;
        ls >> ct >> it >> name;
        if (ct != "uchar" || it != "int") corrupt(p, "unsupported PLY face list type");
        continue;
      }
      ls >> name;
      std::string prop = type;
      prop += ' ';
      prop += name;
      (current == "vertex" ? vprops : fprops).push_back(prop);
    } else if (w == "end_header") {
      break;
    }
  }
  if (nv < 0 || nf < 0) corrupt(p, "missing vertex or face element");
  check_counts(p, nv, nf);
  if (vprops.size() < 3 || vprops.size() > 16) corrupt(p, "vertices need x, y, z (and at most 16 properties)");
  SurfaceMesh m;
  m.vertices.resize(static_cast<size_t>(nv));
  m.triangles.resize(static_cast<size_t>(nf));
  const bool has_label = !fprops.empty();
  const bool has_normals = vprops.size() >= 6;
  if (has_normals) m.normals.resize(static_cast<size_t>(nv));
  if (has_label) m.labels.resize(static_cast<size_t>(nf));
  const auto read_scalar = [&](const std::string& prop) -> double {
    const std::string type = prop.substr(0, prop.find(' '));
    if (!binary) {
      double x;
      if (!(is >> x)) corrupt(p, "truncated");
      return x;
    }
    if (type == "double") {
      double x;
      is.read(reinterpret_cast<char*>(&x), 8);
      return x;
    }
    if (type == "float") {
      float x;
      is.read(reinterpret_cast<char*>(&x), 4);
      return x;
    }
    if (type == "int") {
      int32_t x;
      is.read(reinterpret_cast<char*>(&x), 4);
      return x;
    }
    corrupt(p, "unsupported PLY property type " + type);
  };
  for (int64_t i = 0; i < nv; ++i) {
    double vals[16] = {};
    for (size_t k = 0; k < vprops.size() && k < 16; ++k) vals[k] = read_scalar(vprops[k]);
    m.vertices[static_cast<size_t>(i)] = {vals[0], vals[1], vals[2]};
    if (has_normals) m.normals[static_cast<size_t>(i)] = {vals[3], vals[4], vals[5]};
  }
  for (int64_t i = 0; i < nf; ++i) {
    int count = 0;
    if (binary) {
      uint8_t c = 0;
      is.read(reinterpret_cast<char*>(&c), 1);
      count = c;
    } else {
      is >> count;
    }
    if (count != 3) corrupt(p, "only triangles are supported");
    for (int s = 0; s < 3; ++s) {
      // An ASCII index is read as a double: check its range before the cast (a cast of 1e85 is undefined).
      const double v = read_scalar("int");
      if (!(v >= 0 && v < static_cast<double>(nv))) corrupt(p, "vertex index out of range");
      m.triangles[static_cast<size_t>(i)][static_cast<size_t>(s)] = static_cast<int32_t>(v);
    }
    if (has_label) {
      const double v = read_scalar(fprops[0]);
      if (!(v >= std::numeric_limits<int32_t>::min() && v <= std::numeric_limits<int32_t>::max()))
        corrupt(p, "face label out of range");
      m.labels[static_cast<size_t>(i)] = static_cast<int32_t>(v);
    }
  }
  if (!is) corrupt(p, "truncated");
  return m;
}

SurfaceMesh read_off(const fs::path& p, std::istream& is) {
  std::string magic;
  is >> magic;
  if (magic != "OFF") corrupt(p, "not an OFF file");
  int64_t nv, nf, ne;
  if (!(is >> nv >> nf >> ne)) corrupt(p, "bad counts");
  check_counts(p, nv, nf);
  SurfaceMesh m;
  m.vertices.resize(static_cast<size_t>(nv));
  for (auto& v : m.vertices) is >> v.x >> v.y >> v.z;
  m.triangles.resize(static_cast<size_t>(nf));
  for (auto& t : m.triangles) {
    int c;
    is >> c >> t[0] >> t[1] >> t[2];
    if (c != 3) corrupt(p, "only triangles are supported");
  }
  if (!is) corrupt(p, "truncated");
  return m;
}

SurfaceMesh read_obj(const fs::path& p, std::istream& is) {
  SurfaceMesh m;
  std::string line;
  while (std::getline(is, line)) {
    std::istringstream ls(line);
    std::string w;
    ls >> w;
    if (w == "v") {
      Vec3 v;
      ls >> v.x >> v.y >> v.z;
      m.vertices.push_back(v);
    } else if (w == "f") {
      std::array<int32_t, 3> t{};
      for (int s = 0; s < 3; ++s) {
        std::string tok;
        if (!(ls >> tok)) corrupt(p, "face with fewer than three vertices");
        const std::string index = tok.substr(0, tok.find('/'));
        int32_t k = 0;
        const auto [end, ec] = std::from_chars(index.data(), index.data() + index.size(), k);
        if (ec != std::errc() || end != index.data() + index.size() || k < 1)
          corrupt(p, "face vertex '" + tok + "' is not a vertex number");
        t[static_cast<size_t>(s)] = k - 1;
      }
      m.triangles.push_back(t);
    }
  }
  return m;
}

SurfaceMesh read_stl(const fs::path& p, std::istream& is) {
  char header[80];
  is.read(header, 80);
  uint32_t n = 0;
  is.read(reinterpret_cast<char*>(&n), 4);
  if (!is) corrupt(p, "truncated STL header");
  SurfaceMesh m;
  std::map<std::array<float, 3>, int32_t> index;
  for (uint32_t i = 0; i < n; ++i) {
    float f[12];
    uint16_t attr;
    is.read(reinterpret_cast<char*>(f), 48);
    is.read(reinterpret_cast<char*>(&attr), 2);
    if (!is) corrupt(p, "truncated");
    std::array<int32_t, 3> t{};
    for (int s = 0; s < 3; ++s) {
      const std::array<float, 3> key{f[3 + 3 * s], f[4 + 3 * s], f[5 + 3 * s]};
      auto [it, fresh] = index.emplace(key, static_cast<int32_t>(m.vertices.size()));
      if (fresh) m.vertices.push_back({key[0], key[1], key[2]});
      t[static_cast<size_t>(s)] = it->second;
    }
    m.triangles.push_back(t);
  }
  return m;
}

}  // namespace

void write_surface(const SurfaceMesh& m, const fs::path& path) {
  const std::string ext = full_extension(path);
  using Writer = void (*)(const SurfaceMesh&, std::ostream&);
  static const std::map<std::string, Writer> writers = {
      {".ply", write_ply}, {".off", write_off}, {".obj", write_obj}, {".stl", write_stl}, {".vtp", write_vtp}};
  const auto it = writers.find(ext);
  if (it == writers.end())
    throw IoError("unknown surface format '" + ext + "' for " + path.string() +
                  " (use .ply, .off, .stl, .obj or .vtp)");
  write_atomically(path, [&](const fs::path& tmp) {
    std::ofstream os(tmp, std::ios::binary);
    if (!os) throw IoError("cannot open " + path.string() + " for writing");
    it->second(m, os);
    os.flush();
    if (!os) throw IoError("cannot write " + path.string());
  });
}

SurfaceMesh read_surface(const fs::path& path) {
  if (!fs::exists(path)) throw IoError("file not found: " + path.string());
  std::ifstream is(path, std::ios::binary);
  const std::string ext = full_extension(path);
  SurfaceMesh m;
  if (ext == ".ply")
    m = read_ply(path, is);
  else if (ext == ".off")
    m = read_off(path, is);
  else if (ext == ".obj")
    m = read_obj(path, is);
  else if (ext == ".stl")
    m = read_stl(path, is);
  else
    throw IoError("unknown surface format '" + ext + "' for " + path.string() + " (use .ply, .off, .obj or .stl)");
  for (const auto& t : m.triangles)
    for (int32_t v : t)
      if (v < 0 || v >= static_cast<int32_t>(m.vertices.size())) corrupt(path, "vertex index out of range");
  return m;
}

}  // namespace heartmesh
