// Tetrahedral mesh exports for simulation tools. Coordinates mm, patient LPS, except openCARP
// (.pts in micrometres, as openCARP expects).
//
// Region and surface numbering (labels.h): tetrahedra carry their compartment label 1..6 (the
// compartment whose inner wall is nearest) or 7 when unknown; boundary triangles carry
// 10 + k for the endocardium (inner wall) of compartment k and 20 for the epicardium (outer wall).
// In the combined mesh (blood and wall in one conforming mesh) the endocardium triangles are
// interior faces between a blood and a muscle tetrahedron, listed with the boundary.
#pragma once

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "heartmesh/stuff.h"

namespace heartmesh {

constexpr int16_t kEndocardiumTag = 10;  ///< + compartment label
constexpr int16_t kEpicardiumTag = 20;
/// Blood tetrahedra of the combined mesh (heart.*): 20 + compartment label ("blood_LV", ...),
/// 20 where the compartment is unknown; its muscle tetrahedra keep the wall mesh's labels.
constexpr int16_t kBloodLabelOffset = 20;

/// Writes by extension: .vtu (VTK XML UnstructuredGrid, raw appended binary, cell array "label"; ParaView),
/// .msh (Gmsh 4.1 ASCII, one physical group per tetrahedron label and per boundary tag; Gmsh,
/// FEniCS/dolfinx), .mesh (Medit; MMG, CGAL, TetGen), .elem (openCARP: writes .pts and .elem
/// beside each other, region = label). Temporary name + rename.
void write_tet_mesh(const TetMesh& m, const std::filesystem::path& path);
/// A named array of a .vtu's points or cells: values.size() (or ints.size() for an Int32
/// array) = components x their count.
struct MeshArray {
  std::string name;
  int components = 1;
  std::vector<float> values;
  std::vector<int32_t> ints;  ///< when not empty, the array is Int32 and `values` is unused
  size_t size() const { return ints.empty() ? values.size() : ints.size(); }
};
/// The .vtu of write_tet_mesh with point and cell arrays beside "label" (Float32 or Int32,
/// appended after the mesh's own blocks, so read_vtu reads the mesh back unchanged).
void write_vtu(const TetMesh& m, const std::filesystem::path& path, const std::vector<MeshArray>& point_data,
               const std::vector<MeshArray>& cell_data);
/// openCARP fibres (.lon): "2", then per element its fibre and sheet directions.
void write_carp_fibres(const std::vector<Vec3>& fibre, const std::vector<Vec3>& sheet,
                       const std::filesystem::path& path);
/// An openCARP surface of a mesh written as .pts/.elem: stem.surf (the count, then "Tr i j k"
/// per triangle) and stem.vtx (the count, "intra", then its vertices, ascending), ids from 0.
void write_carp_surface(const std::vector<std::array<int32_t, 3>>& triangles, const std::filesystem::path& stem);

/// Reads a Float32 point or cell array written by write_vtu (by name); IoError when absent.
MeshArray read_vtu_array(const std::filesystem::path& path, const std::string& name);

/// A face of a model for write_mesh_complete: the boundary triangles with `tag`, as `name`.
struct ModelFace {
  std::string name;
  int16_t tag = 0;
};
/// An svMultiPhysics / SimVascular mesh-complete folder: dir/mesh-complete.mesh.vtu (GlobalNodeID
/// per point, GlobalElementID and ModelRegionID per cell), dir/mesh-complete.exterior.vtp (every
/// boundary triangle) and dir/mesh-surfaces/<name>.vtp per face (GlobalNodeID per point,
/// GlobalElementID of the face's tetrahedron and ModelFaceID per triangle); ids from 1, faces
/// numbered in the order given. `boundary_tet` is each boundary triangle's tetrahedron. The
/// folder is replaced whole.
void write_mesh_complete(const TetMesh& m, const std::vector<int32_t>& boundary_tet,
                         const std::vector<ModelFace>& faces, const std::filesystem::path& dir);

/// A mesh of other elements than linear tetrahedra (mesh_elements.h makes them), labelled and tagged
/// as a TetMesh.
struct CellMesh {
  enum class Kind { kQuadraticTet, kHex };
  Kind kind = Kind::kHex;
  std::vector<Vec3> vertices;
  /// Per cell 10 ids (a quadratic tetrahedron: the corners, then the mid-edge nodes of edges 01,
  /// 12, 20, 03, 13, 23: VTK's order) or 8 (a hexahedron: a face's four corners counterclockwise
  /// seen from the opposite face, then the opposite face's in the same order: VTK's and Gmsh's).
  std::vector<int32_t> cells;
  std::vector<int16_t> cell_labels;
  /// Boundary faces, outward: 6 ids (a quadratic triangle: corners, then edges 01, 12, 20) or 4
  /// (a quadrilateral).
  std::vector<int32_t> faces;
  std::vector<int16_t> face_tags;
  int nodes() const { return kind == Kind::kHex ? 8 : 10; }
  int face_nodes() const { return kind == Kind::kHex ? 4 : 6; }
  size_t cell_count() const { return cells.size() / static_cast<size_t>(nodes()); }
};
/// Writes by extension: .vtu (VTK cell types 24 quadratic tetra or 12 hexahedron, cell array
/// "label") or .msh (Gmsh 4.1 binary, element types 11 and 9 or 5 and 3, whose tetrahedra order
/// the last two mid-edge nodes the other way round; groups as write_tet_mesh's).
void write_cell_mesh(const CellMesh& m, const std::filesystem::path& path);

/// Reads back a .vtu written by write_tet_mesh (raw appended arrays, UInt64 headers, tetrahedra,
/// Int32 labels): vertices, tetrahedra and labels. IoError for any other file.
TetMesh read_vtu(const std::filesystem::path& path);

}  // namespace heartmesh
