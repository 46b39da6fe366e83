#include "io/slice_stack.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <numeric>

#include "heartmesh/error.h"
#include "heartmesh/parallel.h"

namespace heartmesh::io_detail {

namespace {

// Spacings within this share of their median are one spacing (scanners round positions to a few
// micrometres; 1 % of a 0.5 mm spacing is 5 um, a hundredth of the smallest voxel in use).
constexpr double kEvenTolerance = 0.01;
// A gap this many median spacings wide or wider is a missing slice: an uneven reconstruction
// interval varies by tens of percent, a missing slice doubles the gap.
constexpr double kMissingGap = 1.5;

std::string mm(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g mm", v);
  return b;
}

}  // namespace

StackPlan plan_stack(const SliceStack& s, const std::string& what) {
  StackPlan plan;
  const size_t n = s.positions.size();
  if (n < 2) throw InvalidInput("not a 3-D volume: " + what + " has one slice");
  if (s.nx < 2 || s.ny < 2) throw InvalidInput("not a 3-D volume: " + what + " has slices one pixel wide");
  // The headers' own geometry, before anything is computed from it: unit row and column cosines
  // at right angles (DICOM's image orientation; written to six decimals, so 1e-3 is generous),
  // positive pixel spacings and finite positions.
  if (std::abs(norm(s.row) - 1) > 1e-3 || std::abs(norm(s.col) - 1) > 1e-3 || std::abs(dot(s.row, s.col)) > 1e-3)
    throw InvalidInput(what + " has an image orientation whose row and column are not unit vectors at right angles");
  if (!(s.row_mm > 0 && s.col_mm > 0 && std::isfinite(s.row_mm) && std::isfinite(s.col_mm)))
    throw InvalidInput(what + " has a pixel spacing that is not positive");
  const double reach = 1e6;  // mm: a kilometre from the scanner's origin is no patient position
  for (const Vec3& p : s.positions)
    if (!(std::abs(p.x) < reach && std::abs(p.y) < reach && std::abs(p.z) < reach))
      throw InvalidInput(what + " has a slice whose image position is not a finite position near the scanner");
  const Vec3 normal = normalized(cross(s.row, s.col));
  plan.order.resize(n);
  std::iota(plan.order.begin(), plan.order.end(), size_t{0});
  const auto along = [&](size_t k) { return dot(s.positions[k], normal); };
  std::stable_sort(plan.order.begin(), plan.order.end(), [&](size_t a, size_t b) { return along(a) < along(b); });
  plan.depth.resize(n);
  for (size_t k = 0; k < n; ++k) plan.depth[k] = along(plan.order[k]) - along(plan.order[0]);
  std::vector<double> gaps(n - 1);
  for (size_t k = 0; k + 1 < n; ++k) gaps[k] = plan.depth[k + 1] - plan.depth[k];
  std::vector<double> sorted = gaps;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2), sorted.end());
  const double median = sorted[sorted.size() / 2];
  const double pixel = std::min(s.row_mm, s.col_mm);
  size_t same = 0, missing = 0, first_missing = 0;
  double widest = 0;
  for (size_t k = 0; k < gaps.size(); ++k) {
    if (gaps[k] < 0.01 * pixel) ++same;
    if (gaps[k] >= kMissingGap * median) {
      if (missing++ == 0) first_missing = k;
      widest = std::max(widest, gaps[k]);
    }
  }
  if (!(median > 0.01 * pixel) || same > 0)
    throw InvalidInput(what + " holds " + std::to_string(same + 1) +
                       " slices at one position (several phases or series in one?): export one volume");
  if (missing > 0) {
    const Vec3 p = s.positions[plan.order[first_missing]];
    throw InvalidInput(what + " misses slices: " + std::to_string(missing) + " gap(s) up to " + mm(widest) +
                       " where the slices are " + mm(median) + " apart (the first after the slice at " +
                       mm(dot(p, normal)) + " along the normal): export the series again");
  }
  double max_dev = 0;
  for (double g : gaps) max_dev = std::max(max_dev, std::abs(g - median));
  // The in-plane offset of each slice from the stack along the normal through the first.
  const Vec3 p0 = s.positions[plan.order[0]];
  double shift = 0;
  for (size_t k = 0; k < n; ++k) {
    const Vec3 d = s.positions[plan.order[k]] - p0;
    shift = std::max(shift, norm(d - normal * dot(d, normal)));
  }
  const bool even = max_dev <= kEvenTolerance * median, tilted = shift >= 0.5 * pixel;
  if (even && !tilted) return plan;
  plan.regular = false;
  const double span = plan.depth.back();
  Grid& g = plan.grid;
  g.size = {s.nx, s.ny, static_cast<int64_t>(std::floor(span / median + 1e-6)) + 1};
  g.spacing = {s.row_mm, s.col_mm, median};
  g.origin = p0;
  for (int r = 0; r < 3; ++r) {
    g.direction(r, 0) = s.row[r];
    g.direction(r, 1) = s.col[r];
    g.direction(r, 2) = normal[r];
  }
  std::string why;
  if (!even)
    why = "slices spaced " + mm(*std::min_element(gaps.begin(), gaps.end())) + " to " +
          mm(*std::max_element(gaps.begin(), gaps.end())) + " apart";
  if (tilted) {
    const double deg = std::atan2(shift, span) * 180.0 / std::numbers::pi;
    char b[96];
    std::snprintf(b, sizeof b, "slices offset along their plane by up to %.3g mm (gantry tilt %.2g deg)", shift, deg);
    why += (why.empty() ? "" : ", ") + std::string(b);
  }
  plan.note = what + ": " + why + "; resampled onto " + mm(median) + " slices along their normal";
  return plan;
}

Volume resample_stack(const SliceStack& s, const StackPlan& plan, const float* pixels, float outside) {
  const Grid& g = plan.grid;
  Volume out(g);
  const Vec3 p0 = s.positions[plan.order[0]];
  const size_t slice_px = static_cast<size_t>(s.nx * s.ny);
  // Slice k's pixel (u, v) lies at positions[k] + u row_mm row + v col_mm col; the output voxel
  // (i, j) of a plane at depth z lies at p0 + i row_mm row + j col_mm col + z normal. Each
  // slice's in-plane offset from p0, in pixels:
  std::vector<double> du(plan.order.size()), dv(plan.order.size());
  for (size_t k = 0; k < plan.order.size(); ++k) {
    const Vec3 d = s.positions[plan.order[k]] - p0;
    du[k] = dot(d, s.row) / s.row_mm;
    dv[k] = dot(d, s.col) / s.col_mm;
  }
  const auto sample = [&](size_t k, double i, double j) -> double {
    const double u = i - du[k], v = j - dv[k];
    if (!(u >= 0 && v >= 0 && u <= static_cast<double>(s.nx - 1) && v <= static_cast<double>(s.ny - 1))) return outside;
    const auto u0 = std::min(static_cast<int64_t>(u), s.nx - 2), v0 = std::min(static_cast<int64_t>(v), s.ny - 2);
    const double fu = u - static_cast<double>(u0), fv = v - static_cast<double>(v0);
    const float* p = pixels + plan.order[k] * slice_px + static_cast<size_t>(v0 * s.nx + u0);
    const auto nx = static_cast<size_t>(s.nx);
    return (1 - fv) * ((1 - fu) * p[0] + fu * p[1]) + fv * ((1 - fu) * p[nx] + fu * p[nx + 1]);
  };
  parallel_for(g.size[2], 1, [&](long k0, long k1) {
    for (long k = k0; k < k1; ++k) {
      const double z = static_cast<double>(k) * g.spacing.z;
      const size_t m = std::min<size_t>(static_cast<size_t>(std::upper_bound(plan.depth.begin(), plan.depth.end(), z) -
                                                            plan.depth.begin()),
                                        plan.depth.size() - 1) -
                       1;
      const double w = std::clamp((z - plan.depth[m]) / (plan.depth[m + 1] - plan.depth[m]), 0.0, 1.0);
      for (int64_t j = 0; j < g.size[1]; ++j)
        for (int64_t i = 0; i < g.size[0]; ++i) {
          const auto di = static_cast<double>(i), dj = static_cast<double>(j);
          const double a = sample(m, di, dj), b = w > 0 ? sample(m + 1, di, dj) : a;
          out.at(i, j, k) = static_cast<float>((1 - w) * a + w * b);
        }
    }
  });
  return out;
}

}  // namespace heartmesh::io_detail
