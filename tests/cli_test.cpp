// The real CLI on bad input: one error line, a non-zero exit, and no output file left behind.
#include <gtest/gtest.h>

#include <fstream>

#include <nlohmann/json.hpp>

#include "heartmesh/labels.h"
#include "heartmesh/phantom.h"
#include "heartmesh/plausibility.h"
#include "heartmesh/preprocess.h"
#include "heartmesh/volume.h"
#include "helpers.h"
#include "variants.h"

using namespace heartmesh;
using namespace heartmesh::test;

namespace {

void expect_one_line_error(const CliResult& r, const std::string& fragment) {
  EXPECT_NE(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("error: "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(fragment), std::string::npos) << "expected '" << fragment << "' in: " << r.output;
  int lines = 0;
  for (char c : r.output) lines += c == '\n';
  EXPECT_EQ(lines, 1) << r.output;
}

bool dir_has_no_files(const std::filesystem::path& d, const std::string& except) {
  for (const auto& e : std::filesystem::directory_iterator(d))
    if (e.path().filename() != except) return false;
  return true;
}

}  // namespace

class ExtractBadInput : public ::testing::Test {
 protected:
  TempDir dir;
  CliResult extract(const std::string& input, const std::string& extra = "") {
    return run_cli("extract " + input + " -o " + (dir / "out.ply").string() + " " + extra);
  }
  void TearDown() override { EXPECT_FALSE(std::filesystem::exists(dir / "out.ply")); }
};

TEST_F(ExtractBadInput, MissingFile) { expect_one_line_error(extract((dir / "nope.nii.gz").string()), "nope.nii.gz"); }

TEST_F(ExtractBadInput, ADirectoryWithoutADicomSeries) {
  std::filesystem::create_directories(dir / "empty");
  expect_one_line_error(extract((dir / "empty").string()), "no DICOM series in directory");
  std::filesystem::create_directories(dir / "junk");
  std::ofstream(dir / "junk/a.dcm") << "not a DICOM file";
  expect_one_line_error(extract((dir / "junk").string()), "no DICOM series in directory");
}

TEST_F(ExtractBadInput, UnknownExtension) {
  std::ofstream(dir / "ct.bmp") << "BM";
  expect_one_line_error(extract((dir / "ct.bmp").string()), "unknown volume format");
}

TEST_F(ExtractBadInput, CorruptHeader) {
  std::ofstream(dir / "ct.nii", std::ios::binary) << std::string(348, '\x7f');
  expect_one_line_error(extract((dir / "ct.nii").string()), "corrupt");
  // MetaIO prints its own parse errors; they must not add lines.
  std::ofstream(dir / "ct.mha") << "ObjectType = Image\nNDims = banana\n";
  expect_one_line_error(extract((dir / "ct.mha").string()), "corrupt header");
}

TEST_F(ExtractBadInput, TruncatedNiiGz) {
  Grid g;
  g.size = {32, 32, 32};
  Volume v(g, 0.f);
  for (size_t i = 0; i < v.data.size(); ++i) v.data[i] = float(i % 1000);
  write_volume(v, dir / "full.nii.gz");
  std::ifstream is(dir / "full.nii.gz", std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(is)), {});
  std::ofstream(dir / "cut.nii.gz", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  expect_one_line_error(extract((dir / "cut.nii.gz").string()), "cut.nii.gz");
}

TEST_F(ExtractBadInput, TwoDimensionalImage) {
  Grid g;
  g.size = {16, 16, 1};
  write_volume(Volume(g, 300.f), dir / "flat.nii.gz");
  expect_one_line_error(extract((dir / "flat.nii.gz").string()), "not a 3-D volume");
}

TEST_F(ExtractBadInput, NoContrast) {
  write_volume(ball_volume(cube_grid(20, 1.0), {10, 10, 10}, 5, 60, 40), dir / "soft.nii.gz");
  expect_one_line_error(extract((dir / "soft.nii.gz").string()), "no contrast");
}

TEST_F(ExtractBadInput, NoVoxelAboveTheIsovalue) {
  write_volume(ball_volume(cube_grid(20, 1.0), {10, 10, 10}, 5, 400, 0), dir / "ball.nii.gz");
  expect_one_line_error(extract((dir / "ball.nii.gz").string(), "--isovalue 900"), "no voxel above the isovalue");
}

TEST_F(ExtractBadInput, IsovalueBelowTheDataRange) {
  write_volume(ball_volume(cube_grid(20, 1.0), {10, 10, 10}, 5, 400, 0), dir / "ball.nii.gz");
  expect_one_line_error(extract((dir / "ball.nii.gz").string(), "--isovalue -500"), "minimum");
}

TEST(Cli, PhantomThenExtractWritesEveryFormat) {
  TempDir dir;
  auto r = run_cli("phantom --size tiny -o " + (dir / "ct.nii.gz").string() + " --labels " +
                   (dir / "truth.nii.gz").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* ext : {".ply", ".off", ".stl", ".obj", ".vtp"}) {
    r = run_cli("extract " + (dir / "ct.nii.gz").string() + " -o " + (dir / (std::string("s") + ext)).string());
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_GT(std::filesystem::file_size(dir / (std::string("s") + ext)), 1000u);
  }
  EXPECT_TRUE(dir_has_no_files(dir.path, "") == false);
}

TEST(Cli, OneSideEnhancedSaysWhichSideIsNotInOneWarningLineAndExits8) {
  // The phantom with the right heart's blood at 150 HU: the model holds the left heart, and the
  // CLI prints the side not enhanced as one warning line.
  TempDir dir;
  PhantomParams p;
  p.size = phantom_size("small");
  p.hu_blood_right = 150;
  write_ct_int16(make_phantom(p).ct, dir / "ct.nii.gz");
  const CliResult r = run_cli("segment " + (dir / "ct.nii.gz").string() + " -o " + (dir / "out").string());
  EXPECT_EQ(r.exit_code, kExitPartialOrImplausible) << r.output;
  size_t lines = 0;
  for (size_t at = r.output.find("heartmesh: warning:"); at != std::string::npos;
       at = r.output.find("heartmesh: warning:", at + 1))
    ++lines;
  EXPECT_EQ(lines, 1u) << r.output;
  EXPECT_NE(r.output.find("heartmesh: warning: RV, RA, PA not enhanced: the model holds the left heart only"),
            std::string::npos)
      << r.output;
  const nlohmann::json recipe = nlohmann::json::parse(std::ifstream(dir / "out/recipe.json"));
  EXPECT_EQ(recipe["segment"]["enhanced"], "left");
}

TEST(Cli, APartialModelIsWrittenWithOneWarningPerFindingAndItsOwnExitCode) {
  // The phantom with the scan starting 8 slices above the LV's lowest: the LV is cut by the
  // field of view, so the model is written, the CLI says so and exits with
  // kExitPartialOrImplausible, not 0 and not an error code.
  TempDir dir;
  const Phantom ph = make_phantom(PhantomParams{});
  const Grid& g = ph.ct.grid;
  int64_t low = g.size[2], high = -1;
  for (int64_t k = 0; k < g.size[2]; ++k)
    for (int64_t j = 0; j < g.size[1]; ++j)
      for (int64_t i = 0; i < g.size[0]; ++i)
        if (ph.labels.at(i, j, k) == kLV) low = std::min(low, k), high = std::max(high, k);
  const bool k_up = g.direction(2, 2) > 0;  // slices run towards the head
  const int64_t k0 = k_up ? low + 8 : 0, k1 = k_up ? g.size[2] : high - 7;
  const Volume ct = crop(ph.ct, {0, g.size[0], 0, g.size[1], k0, k1});
  write_ct_int16(ct, dir / "ct.nii.gz");
  const CliResult r = run_cli("segment " + (dir / "ct.nii.gz").string() + " -o " + (dir / "out").string());
  EXPECT_EQ(r.exit_code, kExitPartialOrImplausible) << r.output;
  EXPECT_NE(r.output.find("heartmesh: warning: LV is cut by the field of view (inferior border)"), std::string::npos)
      << r.output;
  EXPECT_TRUE(std::filesystem::exists(dir / "out/labels.nii.gz"));
  const nlohmann::json s = nlohmann::json::parse(std::ifstream(dir / "out/summary.json"));
  EXPECT_EQ(s["plausibility"]["compartments"]["LV"]["status"], "cut by the field of view");
  EXPECT_TRUE(s["plausibility"]["partial"].get<bool>());
}

TEST(Cli, ATiltedDicomSeriesIsResampledWithOneNoteAndAMissingSliceIsRefusedInOneLine) {
  TempDir dir;
  PhantomParams p;
  p.size = phantom_size("small");
  const Volume ct = make_phantom(p).ct;
  const auto series = variants::dicom_series(ct, "dicom-tilt");
  write_dicom_series(series.slices, dir / "tilted", {}, series.positions);
  const CliResult r = run_cli("segment " + (dir / "tilted").string() + " -o " + (dir / "out").string());
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("heartmesh: note: DICOM series in " + (dir / "tilted").string() +
                          ": slices offset along their plane"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("(gantry tilt 20 deg); resampled onto"), std::string::npos) << r.output;
  const nlohmann::json s = nlohmann::json::parse(std::ifstream(dir / "out/summary.json"));
  ASSERT_EQ(s["input"]["notes"].size(), 1u);
  EXPECT_NE(s["input"]["notes"][0].get<std::string>().find("gantry tilt"), std::string::npos);

  const auto cut = variants::dicom_series(ct, "dicom-missing-slice");
  write_dicom_series(cut.slices, dir / "cut", {}, cut.positions);
  expect_one_line_error(run_cli("segment " + (dir / "cut").string() + " -o " + (dir / "out2").string()),
                        "misses slices: 1 gap(s)");
  EXPECT_FALSE(std::filesystem::exists(dir / "out2"));
}
