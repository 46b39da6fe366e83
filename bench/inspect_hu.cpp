// CT intensities inside reference masks on other grids (nearest voxel): percentiles and a
// histogram per mask. Run: build/bench/inspect_hu CT.nii.gz MASK.nii.gz...
#include <algorithm>
#include <cstdio>
#include <vector>
#include "heartmesh/volume.h"
using namespace heartmesh;
int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: inspect_hu CT MASK...\n");
    return 2;
  }
  const Volume ct = read_volume(argv[1]);
  for (int a = 2; a < argc; ++a) {
    const LabelMap m = read_label_map(argv[a]);
    std::vector<float> v;
    for (int64_t k = 0; k < m.grid.size[2]; ++k)
      for (int64_t j = 0; j < m.grid.size[1]; ++j)
        for (int64_t i = 0; i < m.grid.size[0]; ++i) {
          if (!m.at(i, j, k)) continue;
          const Vec3 p = m.grid.to_physical({double(i), double(j), double(k)});
          const auto q = ct.grid.nearest_voxel(p);
          if (ct.grid.contains(q)) v.push_back(ct.at(q));
        }
    std::sort(v.begin(), v.end());
    std::printf("%s: %zu voxels; pct", argv[a], v.size());
    for (int p : {5, 10, 25, 50, 75, 90, 95}) std::printf(" %d:%.0f", p, v[v.size() * p / 100]);
    std::printf("\n  hist:");
    for (int lo = -200; lo < 1000; lo += 50) {
      size_t c = std::count_if(v.begin(), v.end(), [&](float x) { return x >= lo && x < lo + 50; });
      std::printf(" %d:%zu", lo, c);
    }
    std::printf("\n");
  }
}
