// Automatic blood-pool isovalue from the CT histogram.
#include <algorithm>
#include <cmath>
#include <vector>

#include "heartmesh/error.h"
#include "heartmesh/parallel.h"
#include "heartmesh/surface.h"

namespace heartmesh {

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
  // A peak: a local maximum of the smoothed histogram. The highest one in a window wins.
  const auto best_peak = [&](double from, double to) {
    int best = -1;
    for (int b = std::max(1, bin_of(from)); b <= std::min(n - 2, bin_of(to)); ++b) {
      const double x = s[static_cast<size_t>(b)];
      if (x > 0 && x >= s[static_cast<size_t>(b - 1)] && x >= s[static_cast<size_t>(b + 1)] &&
          (best < 0 || x > s[static_cast<size_t>(best)]))
        best = b;
    }
    return best;
  };
  const int blood = best_peak(150, 1000);
  const double total = static_cast<double>(ct.data.size());
  // The contrast peak must hold a meaningful share of voxels (0.1 %), otherwise it is noise.
  double blood_mass = 0;
  if (blood >= 0)
    for (int d = -8; d <= 8; ++d) {
      const int j = blood + d;
      if (j >= 0 && j < n) blood_mass += h[static_cast<size_t>(j)];
    }
  if (blood < 0 || blood_mass < 1e-3 * total)
    throw InvalidInput("no contrast-enhanced blood pool: the histogram has no peak between 150 and 1000 HU");
  const int tissue = best_peak(-100, std::min(200.0, center(blood) - 100));
  if (tissue < 0)
    throw InvalidInput(
        "no soft-tissue or myocardium peak between -100 and 200 HU: cannot place the blood-pool boundary");
  IsovalueChoice c;
  c.blood_mode = center(blood);
  c.tissue_mode = center(tissue);
  c.isovalue = 0.5 * (c.blood_mode + c.tissue_mode);
  // Dim blood: with 10 HU smoothing, the largest peak between the tissue peak and the isovalue
  // that the 25 HU smoothing merges into neither (more than 25 HU from both).
  s = smoothed(2);
  const int dim = best_peak(c.tissue_mode + 5 * kBin, c.isovalue - 5 * kBin);
  if (dim >= 0) c.dim_mode = center(dim);
  return c;
}

}  // namespace heartmesh
