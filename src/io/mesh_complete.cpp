// The svMultiPhysics / SimVascular "mesh-complete" folder (mesh_io.h): the volume with global
// ids, the exterior and one polygon file per model face, each face's triangles carrying the id of
// the tetrahedron they bound and the face's id.
#include <fstream>
#include <map>

#include "core/atomic_file.h"
#include "heartmesh/error.h"
#include "heartmesh/mesh_io.h"
#include "io/vtk_xml.h"

namespace heartmesh {
namespace fs = std::filesystem;

namespace {

/// A VTK XML PolyData file of triangles with Int32 point and cell arrays (io/vtk_xml.h).
struct PolyFile {
  std::vector<Vec3> points;
  std::vector<std::array<int32_t, 3>> triangles;
  std::vector<MeshArray> point_data, cell_data;  // Int32 (ints)
};

void write_poly(const PolyFile& p, const fs::path& path) {
  write_atomically(path, [&](const fs::path& tmp) {
    std::ofstream os(tmp, std::ios::binary);
    if (!os) throw IoError("cannot open " + path.string() + " for writing");
    vtkxml::AppendedArrays data;
    const size_t nt = p.triangles.size();
    std::string body = "<Points>\n" + data.add("Float64", "", 3, vtkxml::bytes_of(p.points)) + "</Points>\n<Polys>\n";
    body += data.add("Int32", "connectivity", 1, vtkxml::bytes_of(p.triangles));
    const std::vector<int64_t> offsets = vtkxml::uniform_offsets(nt, 3);
    body += data.add("Int64", "offsets", 1, vtkxml::bytes_of(offsets)) + "</Polys>\n<PointData>\n";
    for (const MeshArray& a : p.point_data) body += data.add("Int32", a.name, 1, vtkxml::bytes_of(a.ints));
    body += "</PointData>\n<CellData>\n";
    for (const MeshArray& a : p.cell_data) body += data.add("Int32", a.name, 1, vtkxml::bytes_of(a.ints));
    data.write(os, vtkxml::file_open("PolyData") + "<PolyData>\n<Piece NumberOfPoints=\"" +
                       std::to_string(p.points.size()) + "\" NumberOfPolys=\"" + std::to_string(nt) + "\">\n" + body +
                       "</CellData>\n</Piece>\n</PolyData>\n");
    os.flush();
    if (!os) throw IoError("cannot write " + path.string());
  });
}

/// The triangles (indices into the boundary) as a polygon file with the ids svMultiPhysics reads.
PolyFile face_file(const TetMesh& m, const std::vector<int32_t>& boundary_tet, const std::vector<size_t>& tris,
                   const std::vector<int32_t>& face_id) {
  PolyFile p;
  std::map<int32_t, int32_t> local;  // volume vertex -> this file's, in ascending volume order
  for (size_t f : tris)
    for (int32_t v : m.boundary[f]) local.emplace(v, 0);
  MeshArray node{"GlobalNodeID", 1, {}, {}};
  for (auto& [v, i] : local) {
    i = static_cast<int32_t>(p.points.size());
    p.points.push_back(m.vertices[static_cast<size_t>(v)]);
    node.ints.push_back(v + 1);
  }
  MeshArray element{"GlobalElementID", 1, {}, {}}, model{"ModelFaceID", 1, {}, {}};
  for (size_t k = 0; k < tris.size(); ++k) {
    const auto& t = m.boundary[tris[k]];
    p.triangles.push_back({local[t[0]], local[t[1]], local[t[2]]});
    element.ints.push_back(boundary_tet[tris[k]] + 1);
    model.ints.push_back(face_id[k]);
  }
  p.point_data = {node};
  p.cell_data = {element, model};
  return p;
}

}  // namespace

void write_mesh_complete(const TetMesh& m, const std::vector<int32_t>& boundary_tet,
                         const std::vector<ModelFace>& faces, const fs::path& dir) {
  if (boundary_tet.size() != m.boundary.size())
    throw InvalidParameter("mesh-complete: every boundary triangle needs its tetrahedron");
  std::error_code ec;
  fs::remove_all(dir, ec);
  fs::create_directories(dir / "mesh-surfaces");
  MeshArray node{"GlobalNodeID", 1, {}, {}}, element{"GlobalElementID", 1, {}, {}}, region{"ModelRegionID", 1, {}, {}};
  for (size_t v = 0; v < m.vertices.size(); ++v) node.ints.push_back(static_cast<int32_t>(v + 1));
  for (size_t t = 0; t < m.tets.size(); ++t) {
    element.ints.push_back(static_cast<int32_t>(t + 1));
    region.ints.push_back(1);
  }
  write_vtu(m, dir / "mesh-complete.mesh.vtu", {node}, {element, region});
  std::vector<size_t> all;
  std::vector<int32_t> all_ids;
  for (size_t k = 0; k < faces.size(); ++k) {
    std::vector<size_t> tris;
    for (size_t f = 0; f < m.boundary.size(); ++f)
      if (m.boundary_tags[f] == faces[k].tag) tris.push_back(f);
    if (tris.empty()) continue;
    const std::vector<int32_t> ids(tris.size(), static_cast<int32_t>(k + 1));
    write_poly(face_file(m, boundary_tet, tris, ids), dir / "mesh-surfaces" / (faces[k].name + ".vtp"));
    all.insert(all.end(), tris.begin(), tris.end());
    all_ids.insert(all_ids.end(), ids.begin(), ids.end());
  }
  write_poly(face_file(m, boundary_tet, all, all_ids), dir / "mesh-complete.exterior.vtp");
}

}  // namespace heartmesh
