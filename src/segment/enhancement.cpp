#include "heartmesh/enhancement.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <tuple>

#include "heartmesh/curate.h"
#include "heartmesh/error.h"
#include "heartmesh/labels.h"
#include "heartmesh/preprocess.h"
#include "heartmesh/surface.h"

namespace heartmesh {

nlohmann::json DimSide::to_json() const {
  const auto v = [](const Vec3& p) { return nlohmann::json::array({p.x, p.y, p.z}); };
  return {{"found", found},
          {"level_hu", level_hu},
          {"band_lo_hu", band_lo_hu},
          {"core_radius_mm", core_radius_mm},
          {"core_ml", core_ml},
          {"heart_core_ml", heart_core_ml},
          {"centroid", v(centroid)},
          {"heart_centroid", v(heart_centroid)},
          {"enhanced", to_string(enhanced)}};
}

namespace {

/// Block means of the CT and the heart's share per block, on a grid of blocks `step` voxels wide.
struct Blocks {
  Grid grid;
  std::vector<float> ct;     ///< mean HU per block
  std::vector<float> heart;  ///< share of the block's voxels in a compartment
};

Blocks block_means(const Volume& ct, const LabelMap& heart, const std::array<int64_t, 3>& step) {
  const Grid& g = ct.grid;
  Blocks b;
  b.grid = g;
  for (size_t a = 0; a < 3; ++a) {
    b.grid.size[a] = (g.size[a] + step[a] - 1) / step[a];
    b.grid.spacing[static_cast<int>(a)] = g.spacing[static_cast<int>(a)] * double(step[a]);
  }
  b.grid.origin = g.to_physical({0.5 * double(step[0] - 1), 0.5 * double(step[1] - 1), 0.5 * double(step[2] - 1)});
  const size_t n = static_cast<size_t>(b.grid.voxel_count());
  std::vector<double> sum(n, 0), in(n, 0), count(n, 0);
  for (int64_t k = 0; k < g.size[2]; ++k)
    for (int64_t j = 0; j < g.size[1]; ++j)
      for (int64_t i = 0; i < g.size[0]; ++i) {
        const size_t x = static_cast<size_t>(b.grid.index(i / step[0], j / step[1], k / step[2]));
        sum[x] += ct.at(i, j, k);
        in[x] += is_compartment(heart.at(i, j, k)) ? 1 : 0;
        count[x] += 1;
      }
  b.ct.resize(n);
  b.heart.resize(n);
  for (size_t x = 0; x < n; ++x) {
    b.ct[x] = static_cast<float>(sum[x] / count[x]);
    b.heart[x] = static_cast<float>(in[x] / count[x]);
  }
  return b;
}

/// For every voxel outside the mask, its distance (mm) to the mask: to the nearest mask voxel's
/// centre less the half voxel to the boundary between them (the smallest half-spacing); 0 inside.
std::vector<float> distance_to(const Grid& g, const std::vector<char>& mask) {
  LabelMap m(g);
  for (size_t x = 0; x < mask.size(); ++x) m.data[x] = mask[x] ? 1 : 0;
  const Volume centre = distance_to_mask(m);
  const float half = static_cast<float>(0.5 * std::min({g.spacing.x, g.spacing.y, g.spacing.z}));
  std::vector<float> d(mask.size());
  for (size_t x = 0; x < mask.size(); ++x) d[x] = mask[x] ? 0.0f : std::max(0.0f, centre.data[x] - half);
  return d;
}

/// For every voxel of the mask, how far (mm) it lies inside: its distance to the outside.
std::vector<float> depth_inside(const Grid& g, const std::vector<char>& mask) {
  std::vector<char> outside(mask.size());
  for (size_t x = 0; x < mask.size(); ++x) outside[x] = !mask[x];
  return distance_to(g, outside);
}

/// The mask's face-connected components that hold a voxel where `near` holds.
template <class Near>
std::vector<char> components_near(const Grid& g, const std::vector<char>& mask, Near near) {
  std::vector<char> out(mask.size(), 0), seen(mask.size(), 0);
  std::vector<int64_t> component, stack;
  for (int64_t start = 0; start < g.voxel_count(); ++start) {
    if (!mask[static_cast<size_t>(start)] || seen[static_cast<size_t>(start)]) continue;
    component.clear();
    stack.assign(1, start);
    seen[static_cast<size_t>(start)] = 1;
    bool keep = false;
    while (!stack.empty()) {
      const int64_t x = stack.back();
      stack.pop_back();
      component.push_back(x);
      keep = keep || near(static_cast<size_t>(x));
      const std::array<int64_t, 3> v{x % g.size[0], (x / g.size[0]) % g.size[1], x / (g.size[0] * g.size[1])};
      for (size_t a = 0; a < 3; ++a)
        for (const int64_t dv : {-1, 1}) {
          std::array<int64_t, 3> u = v;
          u[a] += dv;
          if (u[a] < 0 || u[a] >= g.size[a]) continue;
          const int64_t y = g.index(u[0], u[1], u[2]);
          if (mask[static_cast<size_t>(y)] && !seen[static_cast<size_t>(y)]) {
            seen[static_cast<size_t>(y)] = 1;
            stack.push_back(y);
          }
        }
    }
    if (keep)
      for (int64_t x : component) out[static_cast<size_t>(x)] = 1;
  }
  return out;
}

/// Volume (mL) and centroid (mm) of a mask's voxels.
std::pair<double, Vec3> volume_and_centroid(const Grid& g, const std::vector<char>& mask) {
  int64_t n = 0;
  Vec3 sum{};
  for (int64_t k = 0; k < g.size[2]; ++k)
    for (int64_t j = 0; j < g.size[1]; ++j)
      for (int64_t i = 0; i < g.size[0]; ++i)
        if (mask[static_cast<size_t>(g.index(i, j, k))]) {
          ++n;
          sum += g.to_physical({double(i), double(j), double(k)});
        }
  return {double(n) * g.voxel_volume() / 1000.0, n > 0 ? sum / double(n) : Vec3{}};
}

}  // namespace

DimSide find_dim_side(const Volume& ct, const LabelMap& heart, const IsovalueChoice& choice, double isovalue,
                      double core_radius_mm) {
  DimSide d;
  d.core_radius_mm = core_radius_mm;
  if (!ct.grid.same_geometry(heart.grid))
    throw std::logic_error("find_dim_side: the label map is not on the CT's grid");
  if (!choice.dim_mode || *choice.dim_mode >= isovalue || !(core_radius_mm > 0)) return d;
  d.level_hu = *choice.dim_mode;
  d.band_lo_hu = 0.5 * (choice.tissue_mode + d.level_hu);
  std::array<int64_t, 3> step{};
  for (int a = 0; a < 3; ++a)
    step[static_cast<size_t>(a)] = std::max<int64_t>(1, std::llround(0.25 * core_radius_mm / ct.grid.spacing[a]));
  const Blocks b = block_means(ct, heart, step);
  const size_t n = b.ct.size();
  std::vector<char> band(n), in_heart(n);
  for (size_t x = 0; x < n; ++x) {
    band[x] = b.ct[x] >= d.band_lo_hu && b.ct[x] < isovalue;
    in_heart[x] = b.heart[x] >= 0.5f;
  }
  const std::vector<float> band_depth = depth_inside(b.grid, band), heart_depth = depth_inside(b.grid, in_heart);
  const std::vector<float> to_heart = distance_to(b.grid, in_heart);
  const float r = static_cast<float>(core_radius_mm);
  std::vector<char> dim_core(n), heart_core(n);
  for (size_t x = 0; x < n; ++x) {
    dim_core[x] = band[x] && band_depth[x] >= r;
    heart_core[x] = in_heart[x] && heart_depth[x] >= r;
  }
  dim_core = components_near(b.grid, dim_core, [&](size_t x) { return to_heart[x] <= 2 * r; });
  std::tie(d.core_ml, d.centroid) = volume_and_centroid(b.grid, dim_core);
  std::tie(d.heart_core_ml, d.heart_centroid) = volume_and_centroid(b.grid, heart_core);
  const double both = d.core_ml + d.heart_core_ml;
  d.found = d.core_ml > 0 && d.core_ml >= kSeparatePoolShare * both && d.heart_core_ml >= kSeparatePoolShare * both;
  if (d.found) {
    const Vec3 away = d.heart_centroid - d.centroid;
    d.enhanced = away.x + away.y > 0 ? EnhancedSides::kLeft : EnhancedSides::kRight;
  }
  return d;
}

}  // namespace heartmesh
