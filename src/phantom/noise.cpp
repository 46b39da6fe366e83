#include "phantom/noise.h"

#include <cmath>

#include "heartmesh/parallel.h"
#include "heartmesh/preprocess.h"

namespace heartmesh::phantom {
namespace {
uint64_t splitmix(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}
}  // namespace

double gaussian(uint64_t seed, uint64_t index) {
  const uint64_t a = splitmix(seed * 0x632be59bd9b4e019ULL ^ (2 * index));
  const uint64_t b = splitmix(a ^ (2 * index + 1));
  const double u1 = (static_cast<double>(a >> 11) + 0.5) / 9007199254740992.0;
  const double u2 = static_cast<double>(b >> 11) / 9007199254740992.0;
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

void blur_and_noise(Volume& v, double blur_mm, double noise_hu, uint64_t seed) {
  if (blur_mm > 0) v = gaussian_smooth(v, blur_mm);  // the pipeline's own sampled Gaussian
  if (noise_hu > 0) {
    parallel_for(static_cast<long>(v.data.size()), 1 << 16, [&](long b, long e) {
      for (long i = b; i < e; ++i)
        v.data[static_cast<size_t>(i)] += static_cast<float>(noise_hu * gaussian(seed, static_cast<uint64_t>(i)));
    });
  }
}

}  // namespace heartmesh::phantom
