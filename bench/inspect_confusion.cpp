// Diagnostic: where a label map disagrees with the real CT's reference masks.
//   build/bench/inspect_confusion CT LABELS REF_HEART REF_AORTA REF_PA [--out CONFUSION.nii.gz]
// For the aorta and pulmonary-artery references (within 60 mm of the heart, on their own grids):
// their voxels by our label and by CT intensity; for our AO and PA labels: their voxels by the
// reference they fall in. Then each chamber's voxels outside ref_heart by the reference they fall in.
// --out writes, on the CT grid: 1 our PA in the reference PA, 2 our PA outside it, 3 the reference
// PA not ours; 4-6 the same for the AO.
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>

#include "../tests/reference_metrics.h"
#include "heartmesh/labels.h"
#include "heartmesh/volume.h"

using namespace heartmesh;

int main(int argc, char** argv) {
  CLI::App app{"Where a label map disagrees with a CT's reference masks"};
  std::string ct_path, labels_path, heart_path, aorta_path, pa_path, out;
  app.add_option("ct", ct_path)->required();
  app.add_option("labels", labels_path)->required();
  app.add_option("ref_heart", heart_path)->required();
  app.add_option("ref_aorta", aorta_path)->required();
  app.add_option("ref_pa", pa_path)->required();
  app.add_option("--out", out, "write the confusion as a label map on the CT grid");
  CLI11_PARSE(app, argc, argv);
  const Volume ct = read_volume(ct_path);
  const LabelMap lab = read_label_map(labels_path);
  const LabelMap heart = read_label_map(heart_path), aorta = read_label_map(aorta_path), pa = read_label_map(pa_path);
  const std::vector<double> dh = test::distances_to(heart);
  const auto hu_at = [&](const Vec3& p) { return ct.at_point_or(p, -1000.0f); };
  for (const auto& [name, ref, want] :
       {std::tuple{"aorta", &aorta, int16_t(kAO)}, std::tuple{"pulmonary artery", &pa, int16_t(kPA)}}) {
    const Grid& g = ref->grid;
    const std::vector<char> near = test::within_of(g, heart, dh, 60.0);
    int64_t by_label[8] = {}, by_label_dark[8] = {}, ours = 0, ours_in = 0, ours_heart = 0, ours_other = 0,
            ours_none = 0;
    for (int64_t k = 0; k < g.size[2]; ++k)
      for (int64_t j = 0; j < g.size[1]; ++j)
        for (int64_t i = 0; i < g.size[0]; ++i) {
          const size_t idx = static_cast<size_t>(g.index(i, j, k));
          if (!near[idx]) continue;
          const Vec3 p = g.to_physical({double(i), double(j), double(k)});
          const int16_t l = test::sample_nearest(lab, p);
          const int li = is_compartment(l) ? l : 0;
          if (ref->data[idx]) {
            ++by_label[li];
            by_label_dark[li] += hu_at(p) < 250;
          }
          if (l == want) {
            ++ours;
            if (ref->data[idx])
              ++ours_in;
            else if (test::sample_nearest(heart, p))
              ++ours_heart;
            else if (test::sample_nearest(ref == &aorta ? pa : aorta, p))
              ++ours_other;
            else
              ++ours_none;
          }
        }
    std::printf("%s reference (within 60 mm of the heart), by our label (of which < 250 HU):\n ", name);
    for (int l = 0; l <= kPA; ++l)
      std::printf(" %s %lld (%lld)", l ? std::string(label_name(l)).c_str() : "none", (long long)by_label[l],
                  (long long)by_label_dark[l]);
    std::printf(
        "\n  our %s: %lld voxels: in the reference %lld, in ref_heart %lld, in the other vessel %lld, in none %lld\n",
        std::string(label_name(want)).c_str(), (long long)ours, (long long)ours_in, (long long)ours_heart,
        (long long)ours_other, (long long)ours_none);
  }
  const Grid& g = lab.grid;
  if (!out.empty()) {
    LabelMap d(g);
    for (int64_t k = 0; k < g.size[2]; ++k)
      for (int64_t j = 0; j < g.size[1]; ++j)
        for (int64_t i = 0; i < g.size[0]; ++i) {
          const Vec3 p = g.to_physical({double(i), double(j), double(k)});
          const int16_t l = lab.at(i, j, k);
          const bool rp = test::sample_nearest(pa, p) != 0, ra = test::sample_nearest(aorta, p) != 0;
          int16_t v = 0;
          if (l == kPA)
            v = rp ? 1 : 2;
          else if (rp)
            v = 3;
          if (l == kAO)
            v = ra ? 4 : 5;
          else if (ra && v == 0)
            v = 6;
          d.at(i, j, k) = v;
        }
    write_label_map(d, out);
  }
  for (int l = kLV; l <= kRA; ++l) {
    int64_t n = 0, out = 0, out_ao = 0, out_pa = 0;
    for (int64_t k = 0; k < g.size[2]; ++k)
      for (int64_t j = 0; j < g.size[1]; ++j)
        for (int64_t i = 0; i < g.size[0]; ++i) {
          if (lab.at(i, j, k) != l) continue;
          ++n;
          const Vec3 p = g.to_physical({double(i), double(j), double(k)});
          if (test::sample_nearest(heart, p)) continue;
          ++out;
          out_ao += test::sample_nearest(aorta, p) != 0;
          out_pa += test::sample_nearest(pa, p) != 0;
        }
    std::printf("%s: %lld voxels, %lld outside ref_heart (in aorta %lld, in pa %lld)\n",
                std::string(label_name(l)).c_str(), (long long)n, (long long)out, (long long)out_ao, (long long)out_pa);
  }
}
