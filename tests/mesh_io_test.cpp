// Tetrahedral mesh exports, read back by real readers (VTK's and Gmsh's Python modules).
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <sstream>

#include "heartmesh/error.h"
#include "heartmesh/labels.h"
#include "heartmesh/mesh_io.h"
#include "helpers.h"

using namespace heartmesh;
using namespace heartmesh::test;

namespace {

/// Two labelled halves of a ball, boundary tagged by half.
TetMesh labelled_ball() {
  StuffParams p;
  p.spacing_mm = 1.5;
  TetMesh m = stuff({[](const Vec3& x) { return norm(x) - 6; }, {-6, -6, -6}, {6, 6, 6}}, p);
  for (size_t i = 0; i < m.tets.size(); ++i) m.tet_labels[i] = m.vertices[size_t(m.tets[i][0])].x < 0 ? kLV : kRV;
  for (size_t i = 0; i < m.boundary.size(); ++i)
    m.boundary_tags[i] = m.vertices[size_t(m.boundary[i][0])].x < 0 ? kEndocardiumTag + kLV : kEpicardiumTag;
  return m;
}

}  // namespace

TEST(MeshIo, VtuReadByVtk) {
  TempDir dir;
  const TetMesh m = labelled_ball();
  write_tet_mesh(m, dir / "m.vtu");
  auto r = read_back("vtu", dir / "m.vtu");
  EXPECT_EQ(r["cells"], std::to_string(m.tets.size())) << r["output"];
  EXPECT_EQ(r["points"], std::to_string(m.vertices.size()));
  EXPECT_EQ(r["label_array"], "1");
  EXPECT_EQ(r["labels"], "1,2");
}

// Arrays of several compressed blocks (io/vtk_xml.h kBlockBytes), each read back by VTK and by
// meshio with the sums of the mesh written; a surface's .vtp by VTK (meshio 5 reads none).
TEST(MeshIo, CompressedArraysOfManyBlocksReadByVtkAndMeshio) {
  TempDir dir;
  StuffParams p;
  p.spacing_mm = 0.5;
  TetMesh m = stuff({[](const Vec3& x) { return norm(x) - 12; }, {-12, -12, -12}, {12, 12, 12}}, p);
  ASSERT_GT(16 * m.tets.size(), 3 * (size_t{1} << 20)) << "the connectivity spans several blocks";
  double point_sum = 0, label_sum = 0;
  long long conn_sum = 0;
  for (size_t i = 0; i < m.tets.size(); ++i) {
    m.tet_labels[i] = static_cast<int16_t>(1 + i % 7);
    label_sum += m.tet_labels[i];
    for (int32_t v : m.tets[i]) conn_sum += v;
  }
  for (const Vec3& v : m.vertices) point_sum += v.x + v.y + v.z;
  write_tet_mesh(m, dir / "big.vtu");
  auto r = read_back("digest", dir / "big.vtu");
  for (const char* reader : {"vtk", "meshio"}) {
    const std::string k(reader);
    EXPECT_EQ(r[k + "_points"], std::to_string(m.vertices.size())) << r["output"];
    EXPECT_EQ(r[k + "_cells"], std::to_string(m.tets.size()));
    EXPECT_EQ(r[k + "_conn_sum"], std::to_string(conn_sum));
    EXPECT_NEAR(std::stod(r[k + "_point_sum"]), point_sum, 1e-6 * std::abs(point_sum) + 1e-6);
    EXPECT_NEAR(std::stod(r[k + "_cell_label_sum"]), label_sum, 0.5);
  }
  const TetMesh b = read_vtu(dir / "big.vtu");
  EXPECT_EQ(b.tets, m.tets);
  EXPECT_EQ(b.tet_labels, m.tet_labels);
  SurfaceMesh s;
  s.vertices = m.vertices;
  for (size_t i = 0; i < m.boundary.size(); ++i) {
    s.triangles.push_back(m.boundary[i]);
    s.labels.push_back(static_cast<int32_t>(i % 5));
  }
  write_surface(s, dir / "s.vtp");
  r = read_back("digest", dir / "s.vtp");
  long long tri_sum = 0, tri_label_sum = 0;
  for (size_t i = 0; i < s.triangles.size(); ++i) {
    for (int32_t v : s.triangles[i]) tri_sum += v;
    tri_label_sum += s.labels[i];
  }
  EXPECT_EQ(r["vtk_conn_sum"], std::to_string(tri_sum)) << r["output"];
  EXPECT_NEAR(std::stod(r["vtk_cell_label_sum"]), static_cast<double>(tri_label_sum), 0.5);
  EXPECT_NEAR(std::stod(r["vtk_point_sum"]), point_sum, 1e-6 * std::abs(point_sum) + 1e-6);
}

// A compressed block that is corrupt, a block header that claims more than the file holds, or a
// size that deflate cannot reach: refused in one line, before anything that large is allocated.
TEST(MeshIo, CorruptCompressedBlocksAreRefused) {
  TempDir dir;
  write_tet_mesh(labelled_ball(), dir / "m.vtu");
  std::ifstream is(dir / "m.vtu", std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(is)), {});
  const size_t data = bytes.find("\n_") + 2;
  ASSERT_NE(data, std::string::npos + 2);
  const auto with = [&](std::vector<std::pair<size_t, std::string>> edits) {
    std::string b = bytes;
    for (const auto& [at, put] : edits) b.replace(at, put.size(), put);
    std::ofstream(dir / "bad.vtu", std::ios::binary) << b;
    return dir / "bad.vtu";
  };
  const auto u64 = [](uint64_t x) { return std::string(reinterpret_cast<const char*>(&x), 8); };
  // The points' header: blocks, block size, last block's size, then the compressed sizes.
  EXPECT_THROW((void)read_vtu(with({{data + 40, std::string(64, 'x')}})), IoError);    // corrupt deflate data
  EXPECT_THROW((void)read_vtu(with({{data, u64(uint64_t{1} << 40)}})), IoError);       // block count
  EXPECT_THROW((void)read_vtu(with({{data + 8, u64(0)}})), IoError);                   // block size 0
  EXPECT_THROW((void)read_vtu(with({{data + 16, u64(7)}})), IoError);                  // not the points' size
  EXPECT_THROW((void)read_vtu(with({{data + 24, u64(uint64_t{1} << 50)}})), IoError);  // a block's size
  // One full block of 1 GB from a few hundred bytes: refused before it is allocated.
  EXPECT_THROW((void)read_vtu_array(with({{data + 8, u64(uint64_t{1} << 30)}, {data + 16, u64(0)}}), ""), IoError);
  EXPECT_THROW((void)read_vtu_array(with({{data + 40, std::string(64, 'x')}}), ""), IoError);
}

// The report's restart (--from report) reads the wall mesh back from its .vtu.
TEST(MeshIo, VtuReadsBackExactlyAndRefusesTruncatedOrForeignFiles) {
  TempDir dir;
  const TetMesh m = labelled_ball();
  write_tet_mesh(m, dir / "m.vtu");
  const TetMesh b = read_vtu(dir / "m.vtu");
  ASSERT_EQ(b.vertices.size(), m.vertices.size());
  ASSERT_EQ(b.tets, m.tets);
  EXPECT_EQ(b.tet_labels, m.tet_labels);
  for (size_t i = 0; i < m.vertices.size(); ++i) ASSERT_EQ(norm(b.vertices[i] - m.vertices[i]), 0.0);
  std::ifstream is(dir / "m.vtu", std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(is)), {});
  std::ofstream(dir / "cut.vtu", std::ios::binary) << bytes.substr(0, bytes.size() - 100);
  EXPECT_THROW(read_vtu(dir / "cut.vtu"), IoError);
  std::ofstream(dir / "ascii.vtu") << "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\">\n</VTKFile>\n";
  EXPECT_THROW(read_vtu(dir / "ascii.vtu"), IoError);
  EXPECT_THROW(read_vtu(dir / "missing.vtu"), IoError);
}

TEST(MeshIo, MshReadByGmshWithPhysicalGroups) {
  TempDir dir;
  const TetMesh m = labelled_ball();
  write_tet_mesh(m, dir / "m.msh");
  auto r = read_back("msh", dir / "m.msh");
  EXPECT_EQ(r["elements"], std::to_string(m.tets.size() + m.boundary.size())) << r["output"];
  EXPECT_EQ(r["groups"], "2:111:endocardium_LV,2:120:epicardium,3:2:LV,3:3:RV") << r["output"];
  // The binary file as meshio reads it (dolfinx's and FEniCS's converters go through meshio or Gmsh).
  r = read_back("meshio", dir / "m.msh");
  EXPECT_EQ(r["points"], std::to_string(m.vertices.size())) << r["output"];
  size_t tris = 0, tets = 0;
  std::stringstream cells(r["cells"]);
  for (std::string block; std::getline(cells, block, ',');) {
    const size_t colon = block.find(':');
    (block.substr(0, colon) == "tetra" ? tets : tris) += std::stoul(block.substr(colon + 1));
  }
  EXPECT_EQ(tets, m.tets.size()) << r["cells"];
  EXPECT_EQ(tris, m.boundary.size());
  EXPECT_NE(r["cell_data"].find("gmsh:physical"), std::string::npos) << r["cell_data"];
}

TEST(MeshIo, OpenCarpAndMeditCountsMatch) {
  TempDir dir;
  const TetMesh m = labelled_ball();
  write_tet_mesh(m, dir / "m.elem");
  write_tet_mesh(m, dir / "m.mesh");
  std::ifstream pts(dir / "m.pts"), elem(dir / "m.elem");
  size_t np = 0, ne = 0;
  pts >> np;
  elem >> ne;
  EXPECT_EQ(np, m.vertices.size());
  EXPECT_EQ(ne, m.tets.size());
  std::string tt;
  int a, b, c, d, region;
  elem >> tt >> a >> b >> c >> d >> region;
  EXPECT_EQ(tt, "Tt");
  EXPECT_TRUE(region == kLV || region == kRV);
  std::ifstream medit(dir / "m.mesh");
  std::string word;
  size_t tets = 0;
  while (medit >> word)
    if (word == "Tetrahedra") medit >> tets;
  EXPECT_EQ(tets, m.tets.size());
}

TEST(MeshIo, SurfaceVtpReadByVtk) {
  TempDir dir;
  const TetMesh m = labelled_ball();
  const SurfaceMesh s = boundary_surface(m);
  write_surface(s, dir / "b.vtp");
  auto r = read_back("vtp", dir / "b.vtp");
  EXPECT_EQ(r["cells"], std::to_string(s.triangles.size())) << r["output"];
  EXPECT_EQ(r["label_array"], "1");
}

TEST(MeshIo, BadInput) {
  TempDir dir;
  EXPECT_THROW(write_tet_mesh(TetMesh{}, dir / "e.vtu"), EmptyResult);
  EXPECT_THROW(write_tet_mesh(labelled_ball(), dir / "e.xyz"), IoError);
  EXPECT_FALSE(std::filesystem::exists(dir / "e.vtu"));
}

// Inputs the fuzzers (tests/fuzz, scripts/fuzz.sh) found or aimed at, kept as regression tests:
// each is refused with an IoError, never a crash, another exception or an allocation of what a
// header merely claims.
TEST(FuzzFindings, SurfaceReadersRefuseBadNumbersAndCountsTheFileCannotHold) {
  TempDir dir;
  const std::string ply_head =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\n";
  const std::string points = "0 0 0\n1 0 0\n0 1 0\n";
  const std::string ply_triangle = ply_head + "end_header\n" + points;
  const std::string ply_labelled = ply_head + "property int label\nend_header\n" + points;
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf a b c\n"},  // std::stoi threw std::invalid_argument
      {"obj", "v 0 0 0\nf 99999999999 1 1\n"},          // std::stoi threw std::out_of_range
      {"ply",
       "ply\nformat ascii 1.0\nelement vertex 999999999999\nproperty float x\nproperty float y\n"
       "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"},
      // A face index or label beyond int's range was cast from the double it is read as (UBSan).
      {"ply", ply_triangle + "3 0 1 1e85\n"},
      {"ply", ply_triangle + "3 0 1 nan\n"},
      {"ply", ply_triangle + "3 0 1 3\n"},
      {"ply", ply_labelled + "3 0 1 2 1e20\n"},
      {"off", "OFF\n999999999999 999999999999 0\n"},
      {"off", "OFF\n-3 1 0\n"}};
  for (const auto& [ext, text] : cases) {
    const auto p = dir / ("bad." + ext);
    std::ofstream(p, std::ios::binary) << text;
    EXPECT_THROW((void)read_surface(p), IoError) << text;
  }
}

TEST(FuzzFindings, TheVtuReaderRefusesBadNumbersAndArraysLargerThanTheFile) {
  TempDir dir;
  const std::string head =
      "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" "
      "header_type=\"UInt64\" compressor=\"vtkZLibDataCompressor\">\n<UnstructuredGrid>\n";
  const std::vector<std::string> pieces = {
      "<Piece NumberOfPoints=\"x\" NumberOfCells=\"1\">\n",                        // std::stoull threw
      "<Piece NumberOfPoints=\"99999999999999999999999\" NumberOfCells=\"1\">\n",  // out of range
      "<Piece NumberOfPoints=\"4000000000\" NumberOfCells=\"1\">\n"};              // larger than the file
  for (const std::string& piece : pieces) {
    std::ofstream(dir / "bad.vtu", std::ios::binary)
        << head << piece << "</Piece>\n</UnstructuredGrid>\n<AppendedData encoding=\"raw\">\n_"
        << std::string("\x00\x2c\x00\x00\x00\x00\x00\x00", 8);
    EXPECT_THROW((void)read_vtu(dir / "bad.vtu"), IoError) << piece;
    EXPECT_THROW((void)read_vtu_array(dir / "bad.vtu", "fiber"), IoError) << piece;
  }
}
