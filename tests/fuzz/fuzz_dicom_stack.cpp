// libFuzzer harness: our handling of the slices GDCM returns for a DICOM series (io/slice_stack.h):
// the stack's plan (order, spacing, gaps, tilt) and, when it must be resampled, the resampling.
// The input is the geometry a series' headers state, as raw doubles: row and column cosines
// (normalized as the reader does), the pixel spacings, then one image position per slice; the
// first two bytes give the slice's pixels per row and rows (2-9 each), so the pixels stay few.
#include <cstring>
#include <vector>

#include "heartmesh/error.h"
#include "io/slice_stack.h"

namespace {
double take(const uint8_t*& p, const uint8_t* end) {
  double v = 0;
  if (end - p >= static_cast<long>(sizeof v)) {
    std::memcpy(&v, p, sizeof v);
    p += sizeof v;
  }
  return v;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace heartmesh;
  if (size < 2) return 0;
  io_detail::SliceStack s;
  s.nx = 2 + data[0] % 8;
  s.ny = 2 + data[1] % 8;
  const uint8_t* p = data + 2;
  const uint8_t* end = data + size;
  const Vec3 row{take(p, end), take(p, end), take(p, end)}, col{take(p, end), take(p, end), take(p, end)};
  s.row = normalized(row);
  s.col = normalized(col);
  s.row_mm = take(p, end);
  s.col_mm = take(p, end);
  while (end - p >= 24 && s.positions.size() < 64) s.positions.push_back({take(p, end), take(p, end), take(p, end)});
  try {
    const io_detail::StackPlan plan = io_detail::plan_stack(s, "the fuzzed series");
    if (plan.regular) return 0;
    const std::vector<float> pixels(s.positions.size() * static_cast<size_t>(s.nx * s.ny), 1.f);
    const Volume v = io_detail::resample_stack(s, plan, pixels.data(), 0.f);
    (void)v;
  } catch (const Error&) {
  }
  return 0;
}
