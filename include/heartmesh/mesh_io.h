// Tetrahedral mesh exports for simulation tools. Coordinates mm, patient LPS, except openCARP
// (.pts in micrometres, as openCARP expects).
//
// Region and surface numbering (labels.h): tetrahedra carry their compartment label 1..6 (the
// compartment whose inner wall is nearest) or 7 when unknown; boundary triangles carry
// 10 + k for the endocardium (inner wall) of compartment k and 20 for the epicardium (outer wall).
// In the combined mesh (blood and wall in one conforming mesh) the endocardium triangles are
// interior faces between a blood and a muscle tetrahedron, listed with the boundary.
#pragma once

#include <filesystem>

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
/// Reads back a .vtu written by write_tet_mesh (raw appended arrays, UInt64 headers, tetrahedra,
/// Int32 labels): vertices, tetrahedra and labels. IoError for any other file.
TetMesh read_vtu(const std::filesystem::path& path);

}  // namespace heartmesh
