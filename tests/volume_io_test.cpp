#include <gtest/gtest.h>

#include <array>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>

#include "heartmesh/error.h"
#include "heartmesh/volume.h"
#include "helpers.h"
#include "io/slice_stack.h"

using namespace heartmesh;
using heartmesh::test::TempDir;

namespace {

Volume test_volume() {
  Grid g;
  g.size = {7, 5, 4};
  g.spacing = {0.7, 0.9, 1.3};
  g.origin = {-12.5, 30.25, 7.0};
  // A rotation about z by 30 degrees, then a flip of the third axis: a general direction.
  const double c = std::cos(M_PI / 6), s = std::sin(M_PI / 6);
  g.direction.m = {c, -s, 0, s, c, 0, 0, 0, -1};
  Volume v(g);
  for (size_t i = 0; i < v.data.size(); ++i) v.data[i] = static_cast<float>(static_cast<int>(i * 37 % 1500) - 700);
  return v;
}

void expect_same(const Volume& a, const Volume& b, double tol_value, double tol_geom) {
  ASSERT_EQ(a.grid.size, b.grid.size);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(a.grid.spacing[i], b.grid.spacing[i], tol_geom);
    EXPECT_NEAR(a.grid.origin[i], b.grid.origin[i], tol_geom);
  }
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(a.grid.direction.m[size_t(i)], b.grid.direction.m[size_t(i)], tol_geom);
  ASSERT_EQ(a.data.size(), b.data.size());
  for (size_t i = 0; i < a.data.size(); ++i) ASSERT_NEAR(a.data[i], b.data[i], tol_value) << "voxel " << i;
}

}  // namespace

class RoundTrip : public ::testing::TestWithParam<std::string> {};

TEST_P(RoundTrip, KeepsValuesSpacingOriginDirection) {
  TempDir dir;
  const Volume v = test_volume();
  const auto path = dir / ("v" + GetParam());
  write_volume(v, path);
  ASSERT_TRUE(std::filesystem::exists(path));
  expect_same(v, read_volume(path), 0.0, 1e-5);
  // No temporary file is left next to it.
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path))
    files += e.path().string().find(".part-") == std::string::npos ? 1 : 100;
  EXPECT_LE(files, 2);  // .mhd has its .raw beside it
}

INSTANTIATE_TEST_SUITE_P(Formats, RoundTrip, ::testing::Values(".nii", ".nii.gz", ".nrrd", ".mha", ".mhd"));

TEST(VolumeIo, LabelMapRoundTrip) {
  TempDir dir;
  Volume v = test_volume();
  LabelMap l(v.grid);
  for (size_t i = 0; i < l.data.size(); ++i) l.data[i] = static_cast<int16_t>(i % 8);
  for (const char* ext : {".nii.gz", ".nrrd"}) {
    write_label_map(l, dir / (std::string("l") + ext));
    const LabelMap r = read_label_map(dir / (std::string("l") + ext));
    EXPECT_EQ(r.data, l.data);
    EXPECT_TRUE(r.grid.same_geometry(l.grid, 1e-5));
  }
}

TEST(VolumeIo, RawivKeepsValuesAndAxisAlignedGeometry) {
  TempDir dir;
  Volume v = test_volume();
  v.grid.direction = Mat3{};  // .rawiv has no direction cosines
  write_volume(v, dir / "v.rawiv");
  expect_same(v, read_volume(dir / "v.rawiv"), 0.0, 1e-5);
  EXPECT_EQ(std::filesystem::file_size(dir / "v.rawiv"), 68 + 4 * v.data.size());
}

TEST(VolumeIo, DicomSeriesIsSortedByPositionNotFileName) {
  TempDir dir;
  Volume v = test_volume();
  // DICOM slices stack along the normal of their orientation (a right-handed frame).
  v.grid.direction.m[8] = 1;
  // Name the slices in a scrambled order: slice k goes to file number order[k].
  const std::vector<int> order{2, 0, 3, 1};
  write_dicom_series(v, dir / "dicom", order);
  const Volume r = read_volume(dir / "dicom");
  expect_same(v, r, 0.0, 1e-4);
}

namespace {

/// A linear ramp of HU over patient space: bilinear and linear resampling reproduce it exactly,
/// so a series resampled onto the wrong geometry shows as a wrong value.
double ramp(const Vec3& p) { return 8 * p.x - 5 * p.y + 11 * p.z; }

/// Slices of the ramp in the plane of `row` and `col` through each of `positions`.
Volume ramp_slices(const Vec3& row, const Vec3& col, const std::vector<Vec3>& positions) {
  Grid g;
  g.size = {12, 10, static_cast<int64_t>(positions.size())};
  g.spacing = {0.8, 0.7, 1};
  const Vec3 n = cross(row, col);
  for (int r = 0; r < 3; ++r) g.direction(r, 0) = row[r], g.direction(r, 1) = col[r], g.direction(r, 2) = n[r];
  Volume v(g);
  for (int64_t k = 0; k < g.size[2]; ++k)
    for (int64_t j = 0; j < g.size[1]; ++j)
      for (int64_t i = 0; i < g.size[0]; ++i)
        v.at(i, j, k) = static_cast<float>(
            std::round(ramp(positions[static_cast<size_t>(k)] + row * (0.8 * double(i)) + col * (0.7 * double(j)))));
  return v;
}

/// Every voxel that a slice covers holds the ramp at its centre (within the int16 rounding);
/// returns how many did.
int64_t expect_ramp(const Volume& v) {
  const float outside = *std::min_element(v.data.begin(), v.data.end());
  int64_t covered = 0;
  for (int64_t k = 0; k < v.grid.size[2]; ++k)
    for (int64_t j = 0; j < v.grid.size[1]; ++j)
      for (int64_t i = 0; i < v.grid.size[0]; ++i) {
        if (v.at(i, j, k) == outside) continue;
        ++covered;
        const Vec3 p = v.grid.to_physical({double(i), double(j), double(k)});
        EXPECT_NEAR(v.at(i, j, k), ramp(p), 1.01) << i << " " << j << " " << k;
      }
  return covered;
}

const Vec3 kX{1, 0, 0}, kY{0, 1, 0}, kZ{0, 0, 1};

}  // namespace

TEST(VolumeIo, DicomSeriesWithAGantryTiltIsResampledOntoItsTrueGeometry) {
  TempDir dir;
  // Slice planes turned 20 degrees about x, stacked along the table (z) 1.25 mm apart.
  const double t = 20 * M_PI / 180;
  const Vec3 col = kY * std::cos(t) + kZ * std::sin(t);
  std::vector<Vec3> pos;
  for (int k = 0; k < 9; ++k) pos.push_back(Vec3{-4, 3, 10} + kZ * (1.25 * k));
  write_dicom_series(ramp_slices(kX, col, pos), dir / "dicom", {}, pos);
  std::vector<std::string> notes;
  const Volume v = read_volume(dir / "dicom", &notes);
  ASSERT_EQ(notes.size(), 1u);
  EXPECT_NE(notes[0].find("gantry tilt 20 deg"), std::string::npos) << notes[0];
  // Along the slices' normal the table step shrinks to 1.25 cos(20 deg).
  EXPECT_NEAR(v.grid.spacing.z, 1.25 * std::cos(t), 1e-3);
  EXPECT_NEAR(v.grid.direction(2, 1), std::sin(t), 1e-6);
  EXPECT_GT(expect_ramp(v), v.grid.voxel_count() / 2);
}

TEST(VolumeIo, UnevenlySpacedDicomSlicesAreResampledOntoTheirMedianSpacing) {
  TempDir dir;
  std::vector<Vec3> pos;
  double d = 0;
  for (int k = 0; k < 10; ++k, d += (k % 3 == 0 ? 0.9 : (k % 3 == 1 ? 1.0 : 1.2)))
    pos.push_back(Vec3{2, -1, 5} + kZ * d);
  write_dicom_series(ramp_slices(kX, kY, pos), dir / "dicom", {}, pos);
  std::vector<std::string> notes;
  const Volume v = read_volume(dir / "dicom", &notes);
  ASSERT_EQ(notes.size(), 1u);
  EXPECT_NE(notes[0].find("resampled onto 1 mm slices"), std::string::npos) << notes[0];
  EXPECT_NEAR(v.grid.spacing.z, 1.0, 1e-6);
  EXPECT_GE(expect_ramp(v), v.grid.voxel_count() - 1);  // the lowest voxel reads as "outside"
}

TEST(VolumeIo, EvenDicomSlicesAreReadAsTheyAreWithinTheTolerance) {
  TempDir dir;
  std::vector<Vec3> pos;
  for (int k = 0; k < 6; ++k) pos.push_back(Vec3{0, 0, 1.0 * k + (k % 2 ? 0.004 : 0.0)});  // rounding jitter
  write_dicom_series(ramp_slices(kX, kY, pos), dir / "dicom", {}, pos);
  std::vector<std::string> notes;
  const Volume v = read_volume(dir / "dicom", &notes);
  EXPECT_TRUE(notes.empty());
  EXPECT_EQ(v.grid.size[2], 6);
}

TEST(VolumeIo, DicomSeriesWithAMissingSliceOrTwoSlicesAtOnePositionIsRefused) {
  TempDir dir;
  const auto refused = [&](const std::vector<Vec3>& pos, const std::string& name, const std::string& says) {
    write_dicom_series(ramp_slices(kX, kY, pos), dir / name, {}, pos);
    try {
      read_volume(dir / name);
      ADD_FAILURE() << name << " was read";
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
    }
  };
  std::vector<Vec3> gap, twice;
  for (int k = 0; k < 8; ++k)
    if (k != 4) gap.push_back(kZ * (0.5 * k));
  refused(gap, "gap", "misses slices: 1 gap(s) up to 1 mm where the slices are 0.5 mm apart");
  for (int k = 0; k < 8; ++k) twice.push_back(kZ * (0.5 * (k / 2)));  // two phases, one series
  refused(twice, "twice", "slices at one position");
}

TEST(VolumeIo, PhysicalCoordinatesFollowDirection) {
  const Volume v = test_volume();
  const Vec3 p = v.grid.to_physical({1, 2, 3});
  const Vec3 back = v.grid.to_index(p);
  EXPECT_NEAR(back.x, 1, 1e-12);
  EXPECT_NEAR(back.y, 2, 1e-12);
  EXPECT_NEAR(back.z, 3, 1e-12);
  // Third axis flipped: increasing k moves towards inferior (-z).
  EXPECT_LT(v.grid.to_physical({0, 0, 1}).z, v.grid.origin.z);
}

TEST(VolumeIo, MissingFile) { EXPECT_THROW(read_volume("/nonexistent/ct.nii.gz"), IoError); }

TEST(VolumeIo, UnknownExtension) {
  TempDir dir;
  std::ofstream(dir / "ct.xyz") << "hello";
  EXPECT_THROW(read_volume(dir / "ct.xyz"), IoError);
  EXPECT_THROW(write_volume(test_volume(), dir / "out.xyz"), IoError);
  EXPECT_FALSE(std::filesystem::exists(dir / "out.xyz"));
}

TEST(VolumeIo, CorruptHeader) {
  TempDir dir;
  std::ofstream(dir / "bad.nii", std::ios::binary) << std::string(400, 'x');
  std::ofstream(dir / "bad.nrrd") << "NRRD0004\ntype: nonsense\ndimension: 3\n\n";
  std::ofstream(dir / "bad.mha") << "ObjectType = Image\nNDims = banana\n";
  for (const char* f : {"bad.nii", "bad.nrrd", "bad.mha"}) EXPECT_THROW(read_volume(dir / f), IoError) << f;
}

TEST(VolumeIo, TruncatedFiles) {
  TempDir dir;
  const Volume v = test_volume();
  for (const char* ext : {".nii", ".nii.gz", ".nrrd", ".mha"}) {
    const auto full = dir / (std::string("full") + ext), cut = dir / (std::string("cut") + ext);
    write_volume(v, full);
    std::ifstream is(full, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(is)), {});
    std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() * 2 / 3);
    EXPECT_THROW(read_volume(cut), IoError) << ext;
  }
}

TEST(VolumeIo, TwoDimensionalImageIsRejected) {
  TempDir dir;
  Grid g;
  g.size = {8, 8, 1};
  write_volume(Volume(g, 1.f), dir / "flat.nii.gz");
  EXPECT_THROW(read_volume(dir / "flat.nii.gz"), InvalidInput);
}

// Scanners often store CT as unsigned 16-bit with a rescale intercept (NIfTI scl_slope /
// scl_inter): the values read must be the rescaled HU. The header is written byte by byte here,
// as a scanner's converter would.
TEST(VolumeIo, NiftiRescaleSlopeAndInterceptAreApplied) {
  TempDir dir;
  const int nx = 4, ny = 3, nz = 2;
  for (const auto [slope, inter] : {std::pair{1.0f, -1024.0f}, std::pair{2.0f, -1000.0f}}) {
    std::vector<char> h(352, 0);
    const auto put = [&](size_t at, auto v) { std::memcpy(h.data() + at, &v, sizeof v); };
    put(0, int32_t(348));
    const int16_t dim[8] = {3, nx, ny, nz, 1, 1, 1, 1};
    std::memcpy(h.data() + 40, dim, sizeof dim);
    put(70, int16_t(512));  // DT_UINT16
    put(72, int16_t(16));
    const float pixdim[8] = {1, 0.5f, 0.5f, 1.0f, 0, 0, 0, 0};
    std::memcpy(h.data() + 76, pixdim, sizeof pixdim);
    put(108, 352.0f);
    put(112, slope);
    put(116, inter);
    h[123] = 2;            // mm
    put(252, int16_t(1));  // qform: identity rotation, origin 0
    std::memcpy(h.data() + 344, "n+1\0", 4);
    std::vector<uint16_t> data(static_cast<size_t>(nx * ny * nz));
    for (size_t i = 0; i < data.size(); ++i) data[i] = static_cast<uint16_t>(900 + 50 * i);
    const auto path = dir / "ct.nii";
    {
      std::ofstream os(path, std::ios::binary);
      os.write(h.data(), static_cast<std::streamsize>(h.size()));
      os.write(reinterpret_cast<const char*>(data.data()), static_cast<std::streamsize>(2 * data.size()));
    }
    ASSERT_EQ(std::system(("gzip -kf " + path.string()).c_str()), 0);  // and the .nii.gz a converter writes
    for (const auto& file : {path, dir / "ct.nii.gz"}) {
      const Volume v = read_volume(file);
      ASSERT_EQ(v.grid.size, (std::array<int64_t, 3>{nx, ny, nz}));
      EXPECT_DOUBLE_EQ(v.grid.spacing.x, 0.5);
      for (size_t i = 0; i < data.size(); ++i)
        ASSERT_FLOAT_EQ(v.data[i], slope * float(data[i]) + inter) << file << " voxel " << i;
    }
  }
}

// A CT holding NaN or infinite voxels is refused when read (InvalidInput, naming it), in every
// format that can hold them.
TEST(VolumeIo, NanOrInfiniteVoxelsAreRefused) {
  TempDir dir;
  Grid g;
  g.size = {8, 8, 8};
  for (const float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()})
    for (const char* ext : {".nii.gz", ".nii", ".nrrd", ".mha"}) {
      Volume v(g, 40.f);
      v.at(3, 4, 5) = bad;
      const auto path = dir / (std::string("bad") + ext);
      write_volume(v, path);
      try {
        (void)read_volume(path);
        ADD_FAILURE() << ext << " " << bad << ": read without error";
      } catch (const InvalidInput& e) {
        EXPECT_NE(std::string(e.what()).find("NaN or infinite"), std::string::npos) << e.what();
      }
    }
}

// A .rawiv header whose sizes multiply past 64 bits (signed overflow in Grid::voxel_count, found
// by the fuzzer) or past the file's length is refused before anything is allocated.
TEST(FuzzFindings, ARawivHeaderWhoseSizesOverflowOrExceedTheFileIsRefused) {
  TempDir dir;
  const auto header = [](uint32_t nverts, std::array<uint32_t, 3> size) {
    std::string b(68, '\0');
    const auto put = [&](size_t at, uint32_t x) {
      const uint32_t be = __builtin_bswap32(x);
      std::memcpy(b.data() + at, &be, 4);
    };
    put(24, nverts);
    for (int a = 0; a < 3; ++a) put(32 + 4 * static_cast<size_t>(a), size[static_cast<size_t>(a)]);
    const float one = 1.f;
    uint32_t u;
    std::memcpy(&u, &one, 4);
    for (int a = 0; a < 3; ++a) put(56 + 4 * static_cast<size_t>(a), u);  // spacing 1 mm
    return b;
  };
  std::ofstream(dir / "overflow.rawiv", std::ios::binary) << header(8, {4000000000u, 4000000000u, 4000000000u});
  EXPECT_THROW((void)read_volume(dir / "overflow.rawiv"), IoError);
  std::ofstream(dir / "short.rawiv", std::ios::binary) << header(1000000000u, {1000, 1000, 1000});
  EXPECT_THROW((void)read_volume(dir / "short.rawiv"), IoError);
}

// A NIfTI header whose vox_offset is beyond any file (a float cast past uint64_t, undefined
// behaviour found by the fuzzer) or whose dimensions multiply past 64 bits reads as truncated.
TEST(FuzzFindings, ANiftiHeaderWithAnAbsurdOffsetOrSizeIsTruncated) {
  TempDir dir;
  Grid g;
  g.size = {4, 4, 4};
  write_volume(Volume(g, 40.f), dir / "ok.nii");
  std::string b;
  {
    std::ifstream is(dir / "ok.nii", std::ios::binary);
    b.assign(std::istreambuf_iterator<char>(is), {});
  }
  const float huge = 6.2e28f;
  std::string off = b;
  std::memcpy(off.data() + 108, &huge, 4);
  std::ofstream(dir / "offset.nii", std::ios::binary) << off;
  EXPECT_THROW((void)read_volume(dir / "offset.nii"), Error);
  std::string dims = b;
  const int16_t d[8] = {7, 32767, 32767, 32767, 32767, 32767, 32767, 32767};
  std::memcpy(dims.data() + 40, d, sizeof d);
  std::ofstream(dir / "dims.nii", std::ios::binary) << dims;
  EXPECT_THROW((void)read_volume(dir / "dims.nii"), Error);
}

// A series' stated geometry that no scanner writes (row and column not at right angles, a pixel
// spacing of 0, an image position that is not finite: the fuzzer's series made a NaN slice count
// from one) is refused in one line before anything is computed from it.
TEST(FuzzFindings, ASeriesGeometryNoScannerWritesIsRefused) {
  io_detail::SliceStack s;
  s.row = {1, 0, 0};
  s.col = {0, 1, 0};
  s.row_mm = s.col_mm = 0.7;
  s.nx = s.ny = 4;
  for (int k = 0; k < 5; ++k) s.positions.push_back({0, 0, 1.0 * k});
  EXPECT_TRUE(io_detail::plan_stack(s, "series").regular);
  const auto refused = [](const io_detail::SliceStack& bad, const char* why) {
    try {
      (void)io_detail::plan_stack(bad, "series");
      ADD_FAILURE() << "accepted: " << why;
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
    }
  };
  io_detail::SliceStack skew = s;
  skew.col = normalized(Vec3{0.8, 0.6, 0});
  refused(skew, "right angles");
  io_detail::SliceStack flat = s;
  flat.col_mm = 0;
  refused(flat, "pixel spacing");
  io_detail::SliceStack lost = s;
  lost.positions[2].z = std::numeric_limits<double>::quiet_NaN();
  refused(lost, "image position");
  lost.positions[2].z = 1e300;
  refused(lost, "image position");
}
