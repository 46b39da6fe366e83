// Comparing a label map with reference masks on other grids (the shared real CT's
// TotalSegmentator masks): nearest-voxel sampling, a Euclidean distance transform, and the
// figures issue 4 asks for. Header-only, no test framework, so bench/ tools can use it too.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "heartmesh/preprocess.h"
#include "heartmesh/volume.h"

namespace heartmesh::test {

/// Nearest-voxel value of `m` at physical point p (0 outside the grid).
inline int16_t sample_nearest(const LabelMap& m, const Vec3& p) {
  const Vec3 q = m.grid.to_index(p);
  const int64_t i = std::lround(q.x), j = std::lround(q.y), k = std::lround(q.z);
  if (i < 0 || j < 0 || k < 0 || i >= m.grid.size[0] || j >= m.grid.size[1] || k >= m.grid.size[2]) return 0;
  return m.at(i, j, k);
}

/// Dice of label l between `ours` and `other` (any grid), voxel by voxel on `ours`'s grid with
/// `other` sampled at the nearest voxel: how well two runs (another voxel size, noise) agree.
inline double agreement(const LabelMap& ours, const LabelMap& other, int16_t l) {
  int64_t both = 0, sum = 0;
  const Grid& g = ours.grid;
  for (int64_t k = 0; k < g.size[2]; ++k)
    for (int64_t j = 0; j < g.size[1]; ++j)
      for (int64_t i = 0; i < g.size[0]; ++i) {
        const bool x = ours.at(i, j, k) == l;
        const bool y = sample_nearest(other, g.to_physical({double(i), double(j), double(k)})) == l;
        both += 2 * (x && y);
        sum += x + y;
      }
  return double(both) / double(std::max<int64_t>(sum, 1));
}

/// The union of reference masks (any grids) on `g`: 1 where a voxel centre falls on a nonzero
/// voxel of any of them (nearest voxel).
inline LabelMap union_on_grid(const Grid& g, const std::vector<const LabelMap*>& masks) {
  LabelMap out(g);
  for (int64_t k = 0; k < g.size[2]; ++k)
    for (int64_t j = 0; j < g.size[1]; ++j)
      for (int64_t i = 0; i < g.size[0]; ++i) {
        const Vec3 p = g.to_physical({double(i), double(j), double(k)});
        for (const LabelMap* m : masks)
          if (sample_nearest(*m, p)) {
            out.at(i, j, k) = 1;
            break;
          }
      }
  return out;
}

/// Exact Euclidean distance (mm) from every voxel centre of `mask`'s grid to the nearest
/// nonzero voxel centre (the library's ITK distance map). Infinity when the mask is empty.
inline std::vector<double> distances_to(const LabelMap& mask) {
  const bool empty = std::none_of(mask.data.begin(), mask.data.end(), [](int16_t l) { return l != 0; });
  if (empty) return std::vector<double>(mask.data.size(), std::numeric_limits<double>::infinity());
  const Volume d = heartmesh::distance_to_mask(mask);
  return std::vector<double>(d.data.begin(), d.data.end());
}

/// Dice of (labels == label) against the nonzero voxels of `ref`, evaluated on ref's own grid
/// (labels sampled at ref's voxel centres), over the voxels where `where` (on ref's grid) holds.
inline double dice_on_reference_grid(const LabelMap& labels, int16_t label, const LabelMap& ref,
                                     const std::vector<char>& where) {
  int64_t a = 0, b = 0, ab = 0;
  const Grid& g = ref.grid;
  for (int64_t k = 0; k < g.size[2]; ++k)
    for (int64_t j = 0; j < g.size[1]; ++j)
      for (int64_t i = 0; i < g.size[0]; ++i) {
        const size_t idx = static_cast<size_t>(g.index(i, j, k));
        if (!where.empty() && !where[idx]) continue;
        const bool x = sample_nearest(labels, g.to_physical({double(i), double(j), double(k)})) == label;
        const bool y = ref.data[idx] != 0;
        a += x;
        b += y;
        ab += x && y;
      }
  return a + b > 0 ? 2.0 * double(ab) / double(a + b) : 1.0;
}

/// The voxels of `grid` whose centres lie within `mm` of the nonzero voxels of `mask`
/// (distance taken on mask's grid, sampled at the nearest voxel; outside it: false).
inline std::vector<char> within_of(const Grid& grid, const LabelMap& mask, const std::vector<double>& mask_distance,
                                   double mm) {
  std::vector<char> out(static_cast<size_t>(grid.voxel_count()), 0);
  for (int64_t k = 0; k < grid.size[2]; ++k)
    for (int64_t j = 0; j < grid.size[1]; ++j)
      for (int64_t i = 0; i < grid.size[0]; ++i) {
        const Vec3 q = mask.grid.to_index(grid.to_physical({double(i), double(j), double(k)}));
        const int64_t a = std::lround(q.x), b = std::lround(q.y), c = std::lround(q.z);
        if (a < 0 || b < 0 || c < 0 || a >= mask.grid.size[0] || b >= mask.grid.size[1] || c >= mask.grid.size[2])
          continue;
        out[static_cast<size_t>(grid.index(i, j, k))] =
            mask_distance[static_cast<size_t>(mask.grid.index(a, b, c))] <= mm;
      }
  return out;
}

/// Share of the reference heart's voxels brighter than `hu` in the CT (sampled at the nearest CT
/// voxel) that `kept` (on the CT's grid) holds: issue 3's coverage of the blood pool.
inline double bright_coverage(const Volume& ct, const LabelMap& kept, const LabelMap& heart, double hu = 200) {
  int64_t bright = 0, covered = 0;
  const Grid &hg = heart.grid, &g = ct.grid;
  for (int64_t k = 0; k < hg.size[2]; ++k)
    for (int64_t j = 0; j < hg.size[1]; ++j)
      for (int64_t i = 0; i < hg.size[0]; ++i) {
        if (!heart.at(i, j, k)) continue;
        const Vec3 q = g.to_index(hg.to_physical({double(i), double(j), double(k)}));
        const int64_t a = std::lround(q.x), b = std::lround(q.y), c = std::lround(q.z);
        if (a < 0 || b < 0 || c < 0 || a >= g.size[0] || b >= g.size[1] || c >= g.size[2]) continue;
        if (ct.at(a, b, c) <= hu) continue;
        ++bright;
        covered += kept.at(a, b, c) > 0;
      }
  return bright > 0 ? double(covered) / double(bright) : 0.0;
}

/// Share of the voxels of `labels` with a value in [lo, hi] whose centres fall on a nonzero voxel
/// of `mask` (any grid; nearest voxel).
inline double share_inside(const LabelMap& labels, int16_t lo, int16_t hi, const LabelMap& mask) {
  int64_t n = 0, in = 0;
  const Grid& g = labels.grid;
  for (int64_t k = 0; k < g.size[2]; ++k)
    for (int64_t j = 0; j < g.size[1]; ++j)
      for (int64_t i = 0; i < g.size[0]; ++i) {
        const int16_t l = labels.at(i, j, k);
        if (l < lo || l > hi) continue;
        ++n;
        in += sample_nearest(mask, g.to_physical({double(i), double(j), double(k)})) != 0;
      }
  return n > 0 ? double(in) / double(n) : 0.0;
}

/// Share of the voxels of `labels` with a value in [lo, hi] (on the CT grid) that lie within `mm`
/// of the union of the references: issue 3's purity measure, for any set of labels.
inline double share_near(const LabelMap& labels, int16_t lo, int16_t hi, const std::vector<const LabelMap*>& refs,
                         double mm = 3.0) {
  const std::vector<double> d = distances_to(union_on_grid(labels.grid, refs));
  int64_t n = 0, in = 0;
  for (size_t i = 0; i < labels.data.size(); ++i) {
    if (labels.data[i] < lo || labels.data[i] > hi) continue;
    ++n;
    in += d[i] <= mm + 1e-9;
  }
  return n > 0 ? double(in) / double(n) : 0.0;
}

}  // namespace heartmesh::test
