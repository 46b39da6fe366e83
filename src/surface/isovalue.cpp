// Automatic blood-pool isovalue from the CT histogram.
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "heartmesh/error.h"
#include "heartmesh/parallel.h"
#include "heartmesh/surface.h"

namespace heartmesh {

namespace {

/// The mask's box maximum: every voxel within r[a] voxels along each axis a of a set voxel
/// (separable, exact for a box), in time that does not grow with r. Along x, each line in two
/// passes (the nearest set voxel before and after each voxel); along y and z, a window slides
/// over the grid's rows (the contiguous runs of voxels below that axis) keeping, per voxel of a
/// row, how many set voxels it holds.
std::vector<char> box_dilate(const Grid& g, std::vector<char> near, const std::array<int64_t, 3>& r) {
  constexpr int64_t kChunk = 4096;  // voxels of a row per task
  {
    const int64_t len = g.size[0], ra = r[0];
    std::vector<char> next(near.size(), 0);
    parallel_for(g.voxel_count() / len, 256, [&](long l0, long l1) {
      std::vector<int64_t> after(static_cast<size_t>(len));
      for (long line = l0; line < l1; ++line) {
        const char* in = near.data() + line * len;
        char* out = next.data() + line * len;
        int64_t seen = std::numeric_limits<int64_t>::max() / 2;  // the nearest set voxel at or after q
        for (int64_t q = len - 1; q >= 0; --q) {
          if (in[q]) seen = q;
          after[static_cast<size_t>(q)] = seen;
        }
        int64_t before = -std::numeric_limits<int64_t>::max() / 2;  // at or before q
        for (int64_t q = 0; q < len; ++q) {
          if (in[q]) before = q;
          out[q] = q - before <= ra || after[static_cast<size_t>(q)] - q <= ra;
        }
      }
    });
    near.swap(next);
  }
  for (int a = 1; a < 3; ++a) {
    const int64_t row = a == 1 ? g.size[0] : g.size[0] * g.size[1];
    const int64_t len = g.size[static_cast<size_t>(a)], ra = r[static_cast<size_t>(a)];
    const int64_t outer = g.voxel_count() / (row * len), chunks = (row + kChunk - 1) / kChunk;
    std::vector<char> next(near.size(), 0);
    parallel_for(static_cast<long>(outer * chunks), 1, [&](long t0, long t1) {
      std::vector<int32_t> count;
      for (long t = t0; t < t1; ++t) {
        const int64_t o = t / chunks, from = (t % chunks) * kChunk, n = std::min(kChunk, row - from);
        const int64_t base = o * row * len + from;
        count.assign(static_cast<size_t>(n), 0);
        const auto add = [&](int64_t q, int32_t d) {
          const char* m = near.data() + base + q * row;
          for (int64_t i = 0; i < n; ++i) count[static_cast<size_t>(i)] += d * (m[i] != 0);
        };
        for (int64_t q = 0; q < std::min(ra, len); ++q) add(q, 1);
        for (int64_t q = 0; q < len; ++q) {
          if (q + ra < len) add(q + ra, 1);
          if (q - ra - 1 >= 0) add(q - ra - 1, -1);
          char* out = next.data() + base + q * row;
          for (int64_t i = 0; i < n; ++i) out[i] = count[static_cast<size_t>(i)] > 0;
        }
      }
    });
    near.swap(next);
  }
  return near;
}

// Cancellous bone (150-250 HU in adults) reaches blood's intensities inside a cortical shell about
// 1.5 mm thick; a voxel within twice that of the cortex (blur included) lies at the shell.
constexpr double kCortexReachMm = 3.0;

/// The share of the voxels with values in [lo, hi] that lie in bone: connected regions of them
/// (6-neighbours) whose surface voxels lie mostly within kCortexReachMm of a voxel above
/// cortex_hu. A lumen of blood is bounded by soft tissue, cancellous bone by its cortex.
double share_in_bone(const Volume& ct, double lo, double hi, double cortex_hu) {
  const Grid& g = ct.grid;
  const size_t n = ct.data.size();
  std::vector<char> band(n), cortex(n);
  for (size_t x = 0; x < n; ++x) {
    band[x] = ct.data[x] >= lo && ct.data[x] <= hi;
    cortex[x] = ct.data[x] > cortex_hu;
  }
  std::array<int64_t, 3> r{};
  for (int a = 0; a < 3; ++a)
    r[static_cast<size_t>(a)] = static_cast<int64_t>(std::ceil(kCortexReachMm / g.spacing[a]));
  const std::vector<char> near = box_dilate(g, std::move(cortex), r);
  // Each region by a breadth-first walk: its voxels, surface voxels and surface voxels near cortex.
  const int64_t step[3] = {1, g.size[0], g.size[0] * g.size[1]};
  std::vector<char> seen(n, 0);
  std::vector<int64_t> queue;
  int64_t total = 0, in_bone = 0;
  for (size_t start = 0; start < n; ++start) {
    if (!band[start] || seen[start]) continue;
    queue.assign(1, static_cast<int64_t>(start));
    seen[start] = 1;
    int64_t surface = 0, at_cortex = 0;
    for (size_t q = 0; q < queue.size(); ++q) {
      const int64_t x = queue[q];
      const int64_t c[3] = {x % g.size[0], (x / g.size[0]) % g.size[1], x / step[2]};
      bool edge = false;
      for (int a = 0; a < 3; ++a)
        for (const int64_t d : {-1, 1}) {
          const int64_t ca = c[a] + d;
          if (ca < 0 || ca >= g.size[static_cast<size_t>(a)]) {
            edge = true;
            continue;
          }
          const auto y = static_cast<size_t>(x + d * step[a]);
          if (!band[y]) {
            edge = true;
          } else if (!seen[y]) {
            seen[y] = 1;
            queue.push_back(static_cast<int64_t>(y));
          }
        }
      if (edge) ++surface, at_cortex += near[static_cast<size_t>(x)];
    }
    total += static_cast<int64_t>(queue.size());
    if (2 * at_cortex > surface) in_bone += static_cast<int64_t>(queue.size());
  }
  return total == 0 ? 0.0 : static_cast<double>(in_bone) / static_cast<double>(total);
}

}  // namespace

IsovalueChoice auto_isovalue(const Volume& ct) {
  // 5 HU bins over [-200, 1200), smoothed with a 25 HU (sigma) Gaussian to find peaks robustly
  // under noise.
  constexpr double kLo = -200, kHi = 1200, kBin = 5;
  const int n = static_cast<int>((kHi - kLo) / kBin);
  // Counts per fixed block of voxels, summed afterwards: integers, so exact in any order.
  constexpr long kBlock = 1 << 20;
  const long blocks = (static_cast<long>(ct.data.size()) + kBlock - 1) / kBlock;
  std::vector<std::vector<int64_t>> part(static_cast<size_t>(blocks));
  parallel_for(blocks, 1, [&](long b0, long b1) {
    for (long blk = b0; blk < b1; ++blk) {
      std::vector<int64_t> c(static_cast<size_t>(n), 0);
      const size_t e = std::min(ct.data.size(), static_cast<size_t>((blk + 1) * kBlock));
      for (size_t i = static_cast<size_t>(blk * kBlock); i < e; ++i) {
        const int b = static_cast<int>(std::floor((ct.data[i] - kLo) / kBin));
        if (b >= 0 && b < n) ++c[static_cast<size_t>(b)];
      }
      part[static_cast<size_t>(blk)] = std::move(c);
    }
  });
  std::vector<double> h(static_cast<size_t>(n), 0.0);
  for (const auto& c : part)
    for (int b = 0; b < n; ++b) h[static_cast<size_t>(b)] += static_cast<double>(c[static_cast<size_t>(b)]);
  // Smoothed with a Gaussian of `sigma` bins (truncated at 15 bins).
  const auto smoothed = [&](double sigma) {
    const int radius = 15;
    std::vector<double> out(h.size(), 0.0);
    for (int i = 0; i < n; ++i) {
      double acc = 0, wsum = 0;
      for (int d = -radius; d <= radius; ++d) {
        const int j = i + d;
        if (j < 0 || j >= n) continue;
        const double w = std::exp(-0.5 * d * d / (sigma * sigma));
        acc += w * h[static_cast<size_t>(j)];
        wsum += w;
      }
      out[static_cast<size_t>(i)] = acc / wsum;
    }
    return out;
  };
  std::vector<double> s = smoothed(5);
  const auto bin_of = [&](double hu) { return std::clamp(static_cast<int>((hu - kLo) / kBin), 0, n - 1); };
  const auto center = [&](int b) { return kLo + (b + 0.5) * kBin; };
  // A peak: a local maximum of the smoothed histogram. The highest one in a window (of those
  // `accept` takes) wins.
  const auto any = [](int) { return true; };
  const auto best_peak = [&](double from, double to, const auto& accept) {
    int best = -1;
    for (int b = std::max(1, bin_of(from)); b <= std::min(n - 2, bin_of(to)); ++b) {
      const double x = s[static_cast<size_t>(b)];
      if (x > 0 && x >= s[static_cast<size_t>(b - 1)] && x >= s[static_cast<size_t>(b + 1)] && accept(b) &&
          (best < 0 || x > s[static_cast<size_t>(best)]))
        best = b;
    }
    return best;
  };
  const int blood = best_peak(150, 1000, any);
  const double total = static_cast<double>(ct.data.size());
  // A peak must hold a meaningful share of voxels (0.1 %), otherwise it is noise.
  const auto mass = [&](int b) {
    double m = 0;
    for (int d = -8; d <= 8; ++d)
      if (b + d >= 0 && b + d < n) m += h[static_cast<size_t>(b + d)];
    return m;
  };
  if (blood < 0 || mass(blood) < 1e-3 * total)
    throw InvalidInput("no contrast-enhanced blood pool: the histogram has no peak between 150 and 1000 HU");
  // A second blood level: the highest other peak 100 HU or more away, within contrast blood's
  // range (150-650 HU; a bone cortex's blurred shell makes peaks above it).
  int other = best_peak(150, 650, [&](int b) { return std::abs(b - blood) * kBin >= 100 && mass(b) >= 1e-3 * total; });
  // The dimmer level must be blood, not cancellous bone inside its cortex (cortex: brighter than
  // 1.5 times the brighter level, curation's bone bound): most of its voxels outside bone.
  if (other >= 0) {
    const double dimmer = center(std::min(blood, other)), brighter = center(std::max(blood, other));
    if (share_in_bone(ct, dimmer - 5 * kBin, dimmer + 5 * kBin, 1.5 * brighter) >= 0.5) other = -1;
  }
  const int bright = other >= 0 ? std::max(blood, other) : blood;
  const int tissue = best_peak(-100, std::min(200.0, center(std::min(blood, bright)) - 100), any);
  if (tissue < 0)
    throw InvalidInput(
        "no soft-tissue or myocardium peak between -100 and 200 HU: cannot place the blood-pool boundary");
  IsovalueChoice c;
  c.blood_mode = center(bright);
  c.tissue_mode = center(tissue);
  c.isovalue = 0.5 * (c.blood_mode + c.tissue_mode);
  // The finer histogram (10 HU smoothing) shows the levels the 25 HU one merges.
  s = smoothed(2);
  if (other >= 0) {
    // The dim lumens' midpoint with soft tissue; kept the coarse smoothing's width (25 HU, the
    // level separation the histogram resolves) above a tissue peak it would cut in half (where
    // the blood is dim, the midpoint falls on the myocardium).
    const double dim = center(std::min(blood, other));
    double iso = 0.5 * (dim + c.tissue_mode);
    const int wall = best_peak(iso - 5 * kBin, iso, any);
    if (wall >= 0 && center(wall) > c.tissue_mode + 5 * kBin) {
      c.wall_mode = center(wall);
      iso = *c.wall_mode + 5 * kBin;
    }
    if (iso < c.isovalue - 5 * kBin) {  // otherwise the isovalue serves both levels
      c.dim_blood_mode = dim;
      c.dim_isovalue = iso;
      c.bright_blood_hu = 0.5 * (dim + c.blood_mode);
    }
  }
  // Dim blood: the largest peak between the tissue peak and the isovalue, more than 25 HU from
  // both (the coarse smoothing merges it into neither).
  const int dim = best_peak(c.tissue_mode + 5 * kBin, c.isovalue - 5 * kBin, any);
  if (dim >= 0) c.dim_mode = center(dim);
  return c;
}

Volume levelled(const Volume& ct, double isovalue, double dim_isovalue, double bright_blood_hu) {
  // Near the bright blood: a box maximum of radius 2 voxels.
  const auto n = static_cast<long>(ct.data.size());
  constexpr long kGrain = 1 << 16;
  std::vector<char> bright(ct.data.size());
  const auto bright_hu = static_cast<float>(bright_blood_hu);
  parallel_for(n, kGrain, [&](long b, long e) {
    for (long x = b; x < e; ++x) bright[static_cast<size_t>(x)] = ct.data[static_cast<size_t>(x)] >= bright_hu;
  });
  const std::vector<char> near = box_dilate(ct.grid, std::move(bright), {2, 2, 2});
  Volume out(ct.grid);
  const auto shift = static_cast<float>(isovalue - dim_isovalue);
  parallel_for(n, kGrain, [&](long b, long e) {
    for (auto x = static_cast<size_t>(b); x < static_cast<size_t>(e); ++x)
      out.data[x] = near[x] ? ct.data[x] : ct.data[x] + shift;
  });
  return out;
}

}  // namespace heartmesh
