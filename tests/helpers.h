// Shared test helpers: temporary directories, running the CLI, real data lookup, analytic shapes.
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include <functional>
#include <map>

#include "heartmesh/surface.h"
#include "heartmesh/volume.h"

namespace heartmesh::test {

/// A fresh directory under the build tree's temp area, removed at destruction.
struct TempDir {
  std::filesystem::path path;
  TempDir() {
    static int counter = 0;
    path = std::filesystem::temp_directory_path() /
           ("heartmesh-test-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  std::filesystem::path operator/(const std::string& s) const { return path / s; }
};

struct CliResult {
  int exit_code;
  std::string output;  // stdout and stderr
};
/// Runs the real heartmesh binary with the given arguments (a shell string).
/// The CLI with `args`, its output (stdout and stderr) and exit code; `shell_prefix` runs before
/// it in the same shell (e.g. "ulimit -f 100; ", "timeout -s KILL 2 ").
inline CliResult run_cli(const std::string& args, const std::string& shell_prefix = "") {
  const std::string cmd = shell_prefix + std::string(HEARTMESH_CLI) + " " + args + " 2>&1";
  FILE* f = ::popen(cmd.c_str(), "r");
  std::string out;
  char buf[4096];
  while (size_t n = std::fread(buf, 1, sizeof buf, f)) out.append(buf, n);
  const int status = ::pclose(f);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

/// scripts/compare_runs.py on two output directories: "" when they hold the same model (every file
/// byte for byte; summary*.json and report.html without timings and peak memory), else its list
/// of differences. `compared` receives the number of files compared.
inline std::string compare_runs(const std::filesystem::path& a, const std::filesystem::path& b,
                                int* compared = nullptr) {
  const std::string cmd = "/usr/bin/python3 " + std::string(HEARTMESH_SOURCE_DIR) + "/scripts/compare_runs.py " +
                          a.string() + " " + b.string() + " 2>&1";
  FILE* f = ::popen(cmd.c_str(), "r");
  std::string out;
  char buf[4096];
  while (size_t n = std::fread(buf, 1, sizeof buf, f)) out.append(buf, n);
  const int status = ::pclose(f);
  const size_t line = out.rfind(" files compared");
  if (compared && line != std::string::npos) {
    const size_t start = out.rfind('\n', line);
    *compared = std::stoi(out.substr(start == std::string::npos ? 0 : start + 1));
  }
  return WIFEXITED(status) && WEXITSTATUS(status) == 0 ? "" : out;
}

/// Path of a file in ../shared/data, or empty when the data folder is absent.
/// HEARTMESH_DATA in the environment overrides the default location.
inline std::filesystem::path shared_data(const std::string& rel) {
  const char* env = std::getenv("HEARTMESH_DATA");
  const std::filesystem::path p = std::filesystem::path(env ? env : HEARTMESH_SHARED_DATA) / rel;
  return std::filesystem::exists(p) ? p : std::filesystem::path();
}

#define HEARTMESH_REQUIRE_DATA(var, rel)                                 \
  const std::filesystem::path var = ::heartmesh::test::shared_data(rel); \
  if (var.empty()) GTEST_SKIP() << "shared data " << (rel) << " absent (expected in ../shared/data): skipped"

/// A volume with value `inside` in a ball of radius r (mm) around c, `outside` elsewhere,
/// with linear partial-volume ramp over one voxel (exact signed-distance based).
inline Volume ball_volume(const Grid& g, Vec3 c, double r, float inside, float outside) {
  Volume v(g);
  for (int64_t k = 0; k < g.size[2]; ++k)
    for (int64_t j = 0; j < g.size[1]; ++j)
      for (int64_t i = 0; i < g.size[0]; ++i) {
        const double d = norm(g.to_physical({double(i), double(j), double(k)}) - c) - r;
        const double h = g.spacing.x;
        const double t = std::clamp(0.5 - d / h, 0.0, 1.0);
        v.at(i, j, k) = static_cast<float>(outside + t * (inside - outside));
      }
  return v;
}

/// A grid covering the box [lo, hi] with cubic voxels of size h.
inline Grid box_grid(Vec3 lo, Vec3 hi, double h) {
  Grid g;
  g.spacing = {h, h, h};
  g.origin = lo;
  for (int a = 0; a < 3; ++a) g.size[size_t(a)] = int64_t((hi[a] - lo[a]) / h) + 1;
  return g;
}

/// The isosurface of a solid given by its signed distance (negative inside), sampled on g.
inline SurfaceMesh implicit_surface(const Grid& g, const std::function<double(const Vec3&)>& sdf) {
  Volume v(g);
  for (int64_t k = 0; k < g.size[2]; ++k)
    for (int64_t j = 0; j < g.size[1]; ++j)
      for (int64_t i = 0; i < g.size[0]; ++i)
        v.at(i, j, k) = static_cast<float>(-sdf(g.to_physical({double(i), double(j), double(k)})));
  return extract_surface(v, 0.0);
}

/// Runs tests/read_back.py (Debian's python3 with VTK / Gmsh) on a file: its key=value lines.
inline std::map<std::string, std::string> read_back(const std::string& kind, const std::filesystem::path& p) {
  const std::string cmd = "/usr/bin/python3 " + std::string(HEARTMESH_SOURCE_DIR) + "/tests/read_back.py " + kind +
                          " " + p.string() + " 2>&1";
  FILE* f = ::popen(cmd.c_str(), "r");
  std::map<std::string, std::string> out;
  char line[65536];
  while (std::fgets(line, sizeof line, f)) {
    std::string s(line);
    while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
    const auto eq = s.find('=');
    if (eq != std::string::npos)
      out[s.substr(0, eq)] = s.substr(eq + 1);
    else
      out["output"] += s + "\n";
  }
  ::pclose(f);
  return out;
}

inline Grid cube_grid(int64_t n, double spacing, Vec3 origin = {0, 0, 0}) {
  Grid g;
  g.size = {n, n, n};
  g.spacing = {spacing, spacing, spacing};
  g.origin = origin;
  return g;
}

}  // namespace heartmesh::test
