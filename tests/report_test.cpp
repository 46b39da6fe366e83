// The report (src/render/report.cpp) from typed inputs: which panels appear for which inputs, and
// the rho sweep plotted point by point from the curation.
#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <sstream>

#include "heartmesh/report.h"
#include "helpers.h"

using namespace heartmesh;
using heartmesh::test::TempDir;

namespace {

std::string read_text(const std::filesystem::path& p) {
  std::ifstream is(p);
  std::stringstream ss;
  ss << is.rdbuf();
  return ss.str();
}

/// The points of the first polyline inside the SVG with this id.
std::vector<std::pair<double, double>> polyline(const std::string& html, const std::string& id) {
  const size_t at = html.find("<svg id=\"" + id + "\"");
  if (at == std::string::npos) return {};
  const size_t p = html.find("points=\"", at);
  const size_t e = html.find('"', p + 8);
  std::istringstream is(html.substr(p + 8, e - p - 8));
  std::vector<std::pair<double, double>> out;
  std::string xy;
  while (is >> xy) {
    const size_t c = xy.find(',');
    out.push_back({std::stod(xy.substr(0, c)), std::stod(xy.substr(c + 1))});
  }
  return out;
}

}  // namespace

TEST(Report, TheRhoSweepIsPlottedPointByPointFromTheCuration) {
  TempDir dir;
  ReportInputs in;
  in.clean_sweep = {{1.0, 5, 100.0, 50.0}, {2.0, 3, 200.0, 80.0}, {4.0, 1, 400.0, 10.0}};
  in.rho_clean = 4.0;
  in.rho_split = 2.0;
  write_report(in, dir / "report.html");
  const std::string html = read_text(dir / "report.html");
  const auto clusters = polyline(html, "plot_rho");
  ASSERT_EQ(clusters.size(), 3u);
  // x on a log scale from rho 1 to 4: rho 2 lies half way; y: 5 clusters at the top (30), 0 at
  // the axis (240), so 3 clusters at 240 - 210 * 3 / 5 and 1 at 240 - 42.
  EXPECT_NEAR(clusters[1].first, (clusters[0].first + clusters[2].first) / 2, 1e-3);
  EXPECT_NEAR(clusters[0].second, 30.0, 1e-3);
  EXPECT_NEAR(clusters[1].second, 240.0 - 210.0 * 3 / 5, 1e-3);
  EXPECT_NEAR(clusters[2].second, 240.0 - 42.0, 1e-3);
  const auto volume = polyline(html, "plot_rho_volume");
  ASSERT_EQ(volume.size(), 3u);
  EXPECT_NEAR(volume[2].second, 30.0, 1e-3);  // the largest cluster's volume is the largest at rho 4
  // Both rhos marked, each at its own x.
  EXPECT_NE(html.find(">rho_clean</text>"), std::string::npos);
  EXPECT_NE(html.find(">rho_split</text>"), std::string::npos);
}

TEST(Report, MissingInputsLeaveTheirPanelsOutAndThePageIsStillComplete) {
  TempDir dir;
  ReportInputs in;  // nothing at all: no sweep, no volumes, no meshes
  write_report(in, dir / "report.html");
  const std::string html = read_text(dir / "report.html");
  EXPECT_EQ(html.find("id=\"plot_rho\""), std::string::npos);
  for (const std::string& id : report_pictures())
    EXPECT_EQ(html.find("id=\"" + id + "\""), std::string::npos) << id << " drawn without its input";
  EXPECT_EQ(html.rfind("</html>\n"), html.size() - 8);  // written whole, under its final name only
  size_t files = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir.path)) ++files;
  EXPECT_EQ(files, 1u);
}

TEST(Report, AnUnwritableDestinationIsAnErrorAndLeavesNoFile) {
  TempDir dir;
  std::filesystem::create_directories(dir / "report.html");  // a directory where the file should go
  EXPECT_ANY_THROW(write_report(ReportInputs{}, dir / "report.html"));
  EXPECT_TRUE(std::filesystem::is_directory(dir / "report.html"));
  size_t files = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir.path)) ++files;
  EXPECT_EQ(files, 1u);  // no temporary left beside it
}
