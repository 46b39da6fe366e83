// The real CLI on bad input: one error line, a non-zero exit, and no output file left behind.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <unistd.h>

#include <cstring>
#include <fstream>
#include <functional>
#include <limits>

#include <nlohmann/json.hpp>

#include "heartmesh/error.h"
#include "heartmesh/labels.h"
#include "heartmesh/phantom.h"
#include "heartmesh/pipeline.h"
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

namespace {

/// The bytes of a file.
std::string bytes_of(const std::filesystem::path& p) {
  std::ifstream is(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(is), {}};
}

/// A NIfTI-1 file (uncompressed, as write_volume writes it) of a small CT with `patch` applied to
/// its header bytes.
std::filesystem::path patched_nifti(const std::filesystem::path& dir, const std::string& name,
                                    const std::function<void(std::string&)>& patch) {
  write_volume(ball_volume(cube_grid(20, 1.0), {10, 10, 10}, 5, 400, 40), dir / "base.nii");
  std::string b = bytes_of(dir / "base.nii");
  patch(b);
  std::ofstream(dir / name, std::ios::binary) << b;
  return dir / name;
}

void put_f32(std::string& b, size_t at, float x) { std::memcpy(b.data() + at, &x, 4); }
void put_i16(std::string& b, size_t at, int16_t x) { std::memcpy(b.data() + at, &x, 2); }

}  // namespace

// NaN or infinite voxels: ITK 5's NIfTI reader would turn them into 0 unseen.
TEST_F(ExtractBadInput, NanOrInfiniteVoxels) {
  Volume v = ball_volume(cube_grid(20, 1.0), {10, 10, 10}, 5, 400, 40);
  v.at(2, 3, 4) = std::numeric_limits<float>::quiet_NaN();
  write_volume(v, dir / "nan.nii.gz");
  expect_one_line_error(extract((dir / "nan.nii.gz").string()), "NaN or infinite");
  v.at(2, 3, 4) = -std::numeric_limits<float>::infinity();
  write_volume(v, dir / "inf.nrrd");
  expect_one_line_error(extract((dir / "inf.nrrd").string()), "NaN or infinite");
}

// Zero, negative, NaN or absurd voxel spacings (pixdim[1..3] at byte 80 of a NIfTI-1 header).
TEST_F(ExtractBadInput, SpacingThatIsNotPositiveOrNotAScans) {
  const std::vector<std::pair<float, std::string>> cases = {{0.f, "positive"},
                                                            {-1.f, "positive"},
                                                            {std::numeric_limits<float>::quiet_NaN(), "positive"},
                                                            {1e-30f, "not a scan's"},
                                                            {5000.f, "not a scan's"}};
  for (const auto& [d, says] : cases) {
    const auto p = patched_nifti(dir.path, "bad.nii", [&](std::string& b) { put_f32(b, 76 + 4 * 2, d); });
    expect_one_line_error(extract(p.string()), says);
  }
}

// A header that claims more voxels than the machine could hold is refused before anything is
// allocated, naming the memory it needs (exit 7); sizes whose product overflows are refused.
TEST_F(ExtractBadInput, AHugeGridIsRefusedBeforeAllocating) {
  std::ofstream(dir / "huge.nhdr") << "NRRD0004\ntype: short\ndimension: 3\nsizes: 100000 100000 100000\n"
                                      "spacings: 1 1 1\nencoding: raw\nendian: little\ndata file: /dev/zero\n";
  const CliResult r = extract((dir / "huge.nhdr").string());
  expect_one_line_error(r, "GB to read, more than this machine's");
  EXPECT_EQ(r.exit_code, 7);
  std::ofstream(dir / "overflow.nhdr") << "NRRD0004\ntype: short\ndimension: 3\nsizes: 4000000000 4000000000 "
                                          "4000000000\nspacings: 1 1 1\nencoding: raw\nendian: little\ndata file: "
                                          "/dev/zero\n";
  expect_one_line_error(extract((dir / "overflow.nhdr").string()), "overflow.nhdr");
}

// A 4-D volume (several phases) is refused, naming its dimensions; non-orthonormal direction
// cosines (an sform with a shear) are refused.
TEST_F(ExtractBadInput, FourDimensionalOrShearedVolumes) {
  const auto four = patched_nifti(dir.path, "four.nii", [](std::string& b) {
    put_i16(b, 40, 4);       // dim[0]
    put_i16(b, 40 + 6, 10);  // dim[3]: 20 slices as 2 phases of 10
    put_i16(b, 40 + 8, 2);   // dim[4]
  });
  expect_one_line_error(extract(four.string()), "not a 3-D volume");
  const auto sheared = patched_nifti(dir.path, "sheared.nii", [](std::string& b) {
    put_i16(b, 252, 0);  // qform_code: none
    put_i16(b, 254, 1);  // sform_code: scanner
    const float srow[12] = {1, 0.5f, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0};
    std::memcpy(b.data() + 280, srow, sizeof srow);
  });
  expect_one_line_error(extract(sheared.string()), "orthonormal");
}

// A recipe with a wrong value is refused before any stage runs: one line naming the key or the
// value, a non-zero exit, and nothing written (not even the early stages' files).
TEST(Cli, ABadRecipeIsRefusedBeforeAnyStageWritesAFile) {
  TempDir dir;
  write_volume(ball_volume(cube_grid(20, 1.0), {10, 10, 10}, 5, 400, 40), dir / "ct.nii.gz");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {R"({"mesh": {"lattice_mm": 0}})", "lattice spacing must lie in 0.1-20 mm"},
      {R"({"mesh": {"lattice_mm": 1e308}})", "lattice spacing must lie in 0.1-20 mm"},
      {R"({"mesh": {"alpha_long": 5}})", "alpha_long and alpha_short"},
      {R"({"mesh": {"grading_levels": 99}})", "grading_levels"},
      {R"({"offset": {"thickness_mm": {"LV": -2}}})", "wall thickness of LV must be > 0"},
      {R"({"offset": {"thickness_mm": {"RV": 400}}})", "wall thickness of RV is 400 mm"},
      {R"({"fibres": {"alpha_endo_deg": 200}})", "must be in [-90, 90] degrees"},
      {R"({"mesh": {"latice_mm": 1}})", "unknown recipe key 'mesh.latice_mm'"},
      {R"({"mesh": {"lattice_mm": "one"}})", "must be a number"},
      {R"({"mesh": {lattice_mm: 1)", "is not valid JSON"},
      {R"({"output": {"formats": ["vtu", "obj"]}})", "unknown output format 'obj'"},
      {R"({"output": {"formats": "msh"}})", "'output.formats' must be a list of format names"},
      {R"({"surfaces": {"triangles": -5}})", "'surfaces.triangles' must be an integer >= 0"},
      {R"({"surfaces": {"bound_voxels": 0}})", "'surfaces.bound_voxels' must lie in (0, 10]"}};
  for (const auto& [text, says] : cases) {
    std::ofstream(dir / "recipe.json") << text;
    std::filesystem::remove_all(dir / "out");
    const CliResult r = run_cli("run " + (dir / "ct.nii.gz").string() + " -o " + (dir / "out").string() + " --recipe " +
                                (dir / "recipe.json").string());
    expect_one_line_error(r, says);
    EXPECT_TRUE(!std::filesystem::exists(dir / "out") || std::filesystem::is_empty(dir / "out")) << text;
  }
  const CliResult r =
      run_cli("run " + (dir / "ct.nii.gz").string() + " -o " + (dir / "out").string() + " --formats vtu,msh,gltf");
  expect_one_line_error(r, "unknown output format 'gltf' (formats: vtu, vtp, msh, mesh, carp, svmp, stl, nrrd, rawiv");
  EXPECT_FALSE(std::filesystem::exists(dir / "out"));
  const CliResult t =
      run_cli("run " + (dir / "ct.nii.gz").string() + " -o " + (dir / "out").string() + " --surface-triangles -3");
  EXPECT_NE(t.exit_code, 0);
  EXPECT_NE(t.output.find("surface-triangles"), std::string::npos) << t.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "out"));
}

// The format list: canonical order, vtu always, "all" and "default".
TEST(OutputFormats, ParsedInOneOrderWithVtuAlways) {
  using V = std::vector<std::string>;
  EXPECT_EQ(OutputParams::parse("msh"), (V{"vtu", "msh"}));
  EXPECT_EQ(OutputParams::parse(" rawiv, msh ,vtu"), (V{"vtu", "msh", "rawiv"}));
  EXPECT_EQ(OutputParams::parse("default"), OutputParams().formats);
  EXPECT_EQ(OutputParams::parse("all").size(), OutputParams::kFormats.size());
  EXPECT_EQ(OutputParams::parse("default,carp"), (V{"vtu", "vtp", "carp"}));
  EXPECT_THROW((void)OutputParams::parse("msh,ascii"), InvalidParameter);
  Recipe r;
  r.output.formats = OutputParams::parse("svmp,stl");
  EXPECT_EQ(Recipe::from_json(r.to_json()).output.formats, r.output.formats);
}

namespace {

/// The small phantom's CT, written once per test binary.
std::filesystem::path small_phantom() {
  static TempDir* dir = new TempDir;  // kept for the test binary's life
  const auto ct = dir->path / "phantom.nii.gz";
  if (!std::filesystem::exists(ct)) EXPECT_EQ(run_cli("-q phantom --size small -o " + ct.string()).exit_code, 0);
  return ct;
}

/// Files under `d` whose name is a write in progress (write_atomically's "name.part-PID.ext").
std::vector<std::string> partial_files(const std::filesystem::path& d) {
  std::vector<std::string> out;
  for (const auto& e : std::filesystem::recursive_directory_iterator(d))
    if (e.path().filename().string().find(".part-") != std::string::npos) out.push_back(e.path().string());
  return out;
}

}  // namespace

// A disk that fills (here a file-size limit: the write fails with EFBIG, as with ENOSPC) gives one
// line naming the file and why, exit 3, no file cut short under its final name, and no summary
// or report.
TEST(Cli, AFileSizeLimitGivesOneLineAndLeavesNoTruncatedFile) {
  TempDir dir;
  const CliResult r =
      run_cli("-q offset " + small_phantom().string() + " -o " + (dir / "out").string(), "ulimit -f 19000; ");
  expect_one_line_error(r, "(File too large)");
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_TRUE(partial_files(dir / "out").empty());
  EXPECT_FALSE(std::filesystem::exists(dir / "out/summary.json"));
  for (const auto& e : std::filesystem::directory_iterator(dir / "out"))
    EXPECT_NE(std::filesystem::file_size(e.path()), 19000u * 1024u) << e.path() << " is cut at the limit";
}

// A second run into a folder that a run is writing is refused with one line (the folder's lock,
// held here by the test as a running heartmesh would hold it).
TEST(Cli, ASecondRunIntoAFolderBeingWrittenIsRefused) {
  TempDir dir;
  std::filesystem::create_directories(dir / "out");
  const int fd = ::open((dir / "out/.heartmesh.lock").c_str(), O_RDWR | O_CREAT, 0644);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::flock(fd, LOCK_EX | LOCK_NB), 0);
  const CliResult r = run_cli("-q segment " + small_phantom().string() + " -o " + (dir / "out").string());
  ::close(fd);
  expect_one_line_error(r, "is being written by another heartmesh run");
  EXPECT_FALSE(std::filesystem::exists(dir / "out/labels.nii.gz"));
}

// A run killed midway leaves no summary.json or report.html (nothing claims a finished model),
// and the next run into the same folder gives the files of a clean run.
TEST(Cli, AKilledRunLeavesNoSummaryAndTheNextRunGivesACleanRunsFiles) {
  TempDir dir;
  const std::string ct = small_phantom().string();
  // The whole run at a 2 mm lattice takes about 5 s on 2 cores; killed after 2 s, midway.
  const std::string run = "-q run " + ct + " --lattice 2 -o ";
  ASSERT_EQ(run_cli(run + (dir / "clean").string()).exit_code, 0);
  const CliResult killed = run_cli(run + (dir / "out").string(), "timeout -s KILL 2 ");
  EXPECT_NE(killed.exit_code, 0) << "the run ended before it was killed: kill it sooner";
  EXPECT_FALSE(std::filesystem::exists(dir / "out/summary.json"));
  EXPECT_FALSE(std::filesystem::exists(dir / "out/report.html"));
  ASSERT_EQ(run_cli(run + (dir / "out").string()).exit_code, 0);
  EXPECT_TRUE(partial_files(dir / "out").empty());
  int compared = 0;
  EXPECT_EQ(compare_runs(dir / "clean", dir / "out", &compared), "");
  EXPECT_GT(compared, 5);
}

// No patient identifier of a DICOM series reaches any output: the series is given made-up
// identifiers (gdcmanon, Debian's GDCM tools) and every file the run writes, decompressed where
// it is gzip, is searched for them.
TEST(Cli, NoPatientIdentifierOfADicomSeriesReachesAnyOutput) {
  TempDir dir;
  PhantomParams pp;
  pp.size = phantom_size("small");
  write_dicom_series(make_phantom(pp).ct, dir / "plain");
  const std::vector<std::pair<std::string, std::string>> ids = {
      {"0010,0010", "QUIXOTEDOE^JANEMARIE"}, {"0010,0020", "HM7654321"},        {"0010,0030", "19230405"},
      {"0008,0050", "ACC9876543"},           {"0008,0080", "EXAMPLEHOSPITALZ"}, {"0008,0090", "WHOEVERSTRANGE^DRX"}};
  std::string cmd = "gdcmanon --dumb -r -i " + (dir / "plain").string() + " -o " + (dir / "named").string();
  for (const auto& [tag, value] : ids) cmd += " --replace " + tag + "=" + value;
  std::filesystem::create_directories(dir / "named");
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const CliResult r = run_cli("-q run " + (dir / "named").string() + " --lattice 2 -o " + (dir / "out").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  int files = 0;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir / "out")) {
    if (!e.is_regular_file()) continue;
    ++files;
    std::string text = bytes_of(e.path());
    if (e.path().extension() == ".gz") {
      const std::string unz = "gzip -dc '" + e.path().string() + "' > '" + (dir / "unzipped").string() + "'";
      ASSERT_EQ(std::system(unz.c_str()), 0);
      text = bytes_of(dir / "unzipped");
    }
    for (const auto& [tag, value] : ids) {
      EXPECT_EQ(text.find(value), std::string::npos) << value << " (" << tag << ") in " << e.path();
      const std::string part = value.substr(0, value.find('^'));  // a name's family part alone (8+ letters)
      EXPECT_EQ(text.find(part), std::string::npos) << part << " in " << e.path();
    }
  }
  EXPECT_GT(files, 20);
}

// A recipe number too large for its type (nlohmann::json's out_of_range escaped Recipe::load,
// found by the fuzzer) is refused in one line.
TEST(FuzzFindings, ARecipeNumberTooLargeForItsTypeIsRefusedInOneLine) {
  TempDir dir;
  write_volume(ball_volume(cube_grid(20, 1.0), {10, 10, 10}, 5, 400, 40), dir / "ct.nii.gz");
  std::ofstream(dir / "recipe.json") << R"({"mesh": {"grading_levels": 4444008063e92073987072911}})";
  const CliResult r = run_cli("run " + (dir / "ct.nii.gz").string() + " -o " + (dir / "out").string() + " --recipe " +
                              (dir / "recipe.json").string());
  expect_one_line_error(r, "holds a value that cannot be read");
}

// Another scan's recipe (its atoms' assignments keyed by their centres): the same phantom moved
// by 30 mm matches none of them, and the run is refused in one line before any label map.
TEST(Cli, AnotherScansAssignmentsAreRefusedInOneLine) {
  TempDir dir;
  ASSERT_EQ(run_cli("-q segment " + small_phantom().string() + " -o " + (dir / "first").string()).exit_code, 0);
  Volume moved = read_volume(small_phantom());
  moved.grid.origin = moved.grid.origin + Vec3{30, 0, 0};
  write_volume(moved, dir / "moved.nii.gz");
  const CliResult r = run_cli("segment " + (dir / "moved.nii.gz").string() + " -o " + (dir / "out").string() +
                              " --recipe " + (dir / "first/recipe.json").string());
  expect_one_line_error(r, "recipe does not match this scan");
  EXPECT_FALSE(std::filesystem::exists(dir / "out/labels.nii.gz"));
  EXPECT_FALSE(std::filesystem::exists(dir / "out/summary.json"));
}
