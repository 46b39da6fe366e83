#include "heartmesh/preprocess.h"

#include <itkCurvatureAnisotropicDiffusionImageFilter.h>
#include <itkLinearInterpolateImageFunction.h>
#include <itkResampleImageFilter.h>
#include <itkSignedMaurerDistanceMapImageFilter.h>

#include <algorithm>
#include <cmath>

#include "heartmesh/error.h"
#include "heartmesh/parallel.h"
#include "io/itk_convert.h"

namespace heartmesh {

using ItkF = itk::Image<float, 3>;

template <class T>
Image<T> crop(const Image<T>& v, const std::array<int64_t, 6>& r) {
  const auto& g = v.grid;
  for (int a = 0; a < 3; ++a) {
    const int64_t lo = r[static_cast<size_t>(2 * a)], hi = r[static_cast<size_t>(2 * a + 1)];
    if (lo < 0 || hi > g.size[static_cast<size_t>(a)] || hi - lo < 2)
      throw InvalidParameter("crop range [" + std::to_string(lo) + ", " + std::to_string(hi) + ") on axis " +
                             std::to_string(a) + " is empty or outside the volume (size " +
                             std::to_string(g.size[static_cast<size_t>(a)]) + ")");
  }
  Grid out = g;
  out.size = {r[1] - r[0], r[3] - r[2], r[5] - r[4]};
  out.origin = g.to_physical({static_cast<double>(r[0]), static_cast<double>(r[2]), static_cast<double>(r[4])});
  Image<T> c(out);
  for (int64_t k = 0; k < out.size[2]; ++k)
    for (int64_t j = 0; j < out.size[1]; ++j)
      for (int64_t i = 0; i < out.size[0]; ++i) c.at(i, j, k) = v.at(i + r[0], j + r[2], k + r[4]);
  return c;
}
template Volume crop(const Volume&, const std::array<int64_t, 6>&);
template LabelMap crop(const LabelMap&, const std::array<int64_t, 6>&);

Volume resample(const Volume& v, double spacing_mm) {
  if (!(spacing_mm > 0)) throw InvalidParameter("resampling spacing must be > 0 mm");
  const auto& g = v.grid;
  Grid out = g;
  for (int a = 0; a < 3; ++a) {
    const double extent = g.spacing[a] * static_cast<double>(g.size[static_cast<size_t>(a)]);
    out.size[static_cast<size_t>(a)] = std::max<int64_t>(2, static_cast<int64_t>(std::floor(extent / spacing_mm)));
    out.spacing[a] = spacing_mm;
  }
  // Keep the corner of the field of view (the outer face of voxel 0) where it was.
  Vec3 shift;
  for (int a = 0; a < 3; ++a) shift[a] = 0.5 * (spacing_mm - g.spacing[a]);
  out.origin = g.origin + g.direction * shift;
  if (out.voxel_count() > (int64_t(1) << 31)) throw ResourceError("resampled volume would exceed 2^31 voxels");
  return resample_onto(v, out, value_range(v).first);
}

Volume resample_onto(const Volume& v, const Grid& target, float outside) {
  auto f = itk::ResampleImageFilter<ItkF, ItkF>::New();
  f->SetInput(itkconv::to_itk(v));
  auto ref = ItkF::New();
  itkconv::set_geometry<float>(ref.GetPointer(), target);
  f->SetUseReferenceImage(true);
  f->SetReferenceImage(ref);
  f->SetInterpolator(itk::LinearInterpolateImageFunction<ItkF, double>::New());
  f->SetDefaultPixelValue(outside);
  f->Update();
  return itkconv::from_itk<float, float>(f->GetOutput());
}

// Separable convolution with the sampled Gaussian, truncated at 3 sigma and normalised to sum 1,
// edges replicated, in place on one copy of the input: every line is read into a local buffer
// before it is written, and lines are disjoint. Lines along y and z are taken 16 neighbouring x
// at a time, so every load is a run of 16 floats instead of one float per cache line. Each
// output value is the same sum in the same order whatever the blocking, so the result does not
// depend on the thread count. (ITK's recursive Gaussian took 4.5 s on the seed-sized 96 M-voxel
// volume, and its IIR approximation is poor below one voxel sigma, the denoising default.)
Volume gaussian_smooth(const Volume& v, double sigma_mm) {
  if (!(sigma_mm > 0)) throw InvalidParameter("Gaussian sigma must be > 0 mm");
  const auto& n = v.grid.size;
  Volume a(v.grid);
  parallel_for(static_cast<long>(v.data.size()), 1 << 16,
               [&](long b, long e) { std::copy(v.data.begin() + b, v.data.begin() + e, a.data.begin() + b); });
  float* data = a.data.data();
  constexpr int64_t kLanes = 16;
  for (int axis = 0; axis < 3; ++axis) {
    const double s = sigma_mm / v.grid.spacing[axis];
    const int64_t r = std::min<int64_t>(n[static_cast<size_t>(axis)] - 1, static_cast<int64_t>(std::ceil(3 * s)));
    if (r < 1) continue;
    std::vector<float> w(static_cast<size_t>(2 * r + 1));
    double sum = 0;
    for (int64_t t = -r; t <= r; ++t)
      sum += w[static_cast<size_t>(t + r)] = static_cast<float>(std::exp(-0.5 * double(t * t) / (s * s)));
    for (float& x : w) x = static_cast<float>(x / sum);
    const int64_t len = n[static_cast<size_t>(axis)];
    const int64_t padded = len + 2 * r;
    if (axis == 0) {
      const int64_t lines = n[1] * n[2];
      parallel_for(static_cast<long>(lines), 256, [&](long l0, long l1) {
        std::vector<float> line(static_cast<size_t>(padded));
        for (long l = l0; l < l1; ++l) {
          float* base = data + l * n[0];
          for (int64_t q = 0; q < padded; ++q)
            line[static_cast<size_t>(q)] = base[std::clamp<int64_t>(q - r, 0, len - 1)];
          for (int64_t q = 0; q < len; ++q) {
            float acc = 0;
            for (int64_t t = 0; t <= 2 * r; ++t) acc += w[static_cast<size_t>(t)] * line[static_cast<size_t>(q + t)];
            base[q] = acc;
          }
        }
      });
      continue;
    }
    // y lines over (i, k), z lines over (i, j); blocks of kLanes consecutive i.
    const int64_t stride = axis == 1 ? n[0] : n[0] * n[1];
    const int64_t outer = axis == 1 ? n[2] : n[1];
    const int64_t outer_step = axis == 1 ? n[0] * n[1] : n[0];
    const int64_t iblocks = (n[0] + kLanes - 1) / kLanes;
    parallel_for(static_cast<long>(outer * iblocks), 16, [&](long b0, long b1) {
      std::vector<float> buf(static_cast<size_t>(padded * kLanes));
      float acc[kLanes];
      for (long blk = b0; blk < b1; ++blk) {
        const int64_t o = blk / iblocks, i0 = (blk % iblocks) * kLanes, lanes = std::min(kLanes, n[0] - i0);
        float* base = data + o * outer_step + i0;
        for (int64_t q = 0; q < padded; ++q) {
          const float* src = base + std::clamp<int64_t>(q - r, 0, len - 1) * stride;
          for (int64_t c = 0; c < lanes; ++c) buf[static_cast<size_t>(q * kLanes + c)] = src[c];
        }
        for (int64_t q = 0; q < len; ++q) {
          for (int64_t c = 0; c < kLanes; ++c) acc[c] = 0;
          for (int64_t t = 0; t <= 2 * r; ++t) {
            const float wt = w[static_cast<size_t>(t)];
            const float* row = &buf[static_cast<size_t>((q + t) * kLanes)];
            for (int64_t c = 0; c < kLanes; ++c) acc[c] += wt * row[c];
          }
          float* dst = base + q * stride;
          for (int64_t c = 0; c < lanes; ++c) dst[c] = acc[c];
        }
      }
    });
  }
  return a;
}

Volume anisotropic_diffusion(const Volume& v, int iterations) {
  if (iterations <= 0) throw InvalidParameter("diffusion iterations must be > 0");
  auto f = itk::CurvatureAnisotropicDiffusionImageFilter<ItkF, ItkF>::New();
  f->SetInput(itkconv::to_itk(v));
  f->SetNumberOfIterations(static_cast<unsigned>(iterations));
  f->SetTimeStep(0.0625);
  f->SetConductanceParameter(3.0);
  f->Update();
  return itkconv::from_itk<float, float>(f->GetOutput());
}

Volume distance_to_mask(const LabelMap& mask) {
  // Outside, the signed map is the distance to the mask's boundary voxels: its nearest voxels.
  using Filter = itk::SignedMaurerDistanceMapImageFilter<itkconv::ItkImage<int16_t>, ItkF>;
  auto f = Filter::New();
  f->SetInput(itkconv::to_itk(mask));
  f->SetInsideIsPositive(false);
  f->SetSquaredDistance(false);
  f->SetUseImageSpacing(true);
  f->SetBackgroundValue(0);
  f->Update();
  Volume d = itkconv::from_itk<float, float>(f->GetOutput());
  for (size_t x = 0; x < d.data.size(); ++x) d.data[x] = mask.data[x] != 0 ? 0.0f : std::max(0.0f, d.data[x]);
  return d;
}

Volume preprocess(const Volume& v, const PreprocessParams& p) {
  Volume out = p.crop ? crop(v, *p.crop) : v;
  if (p.spacing_mm) out = resample(out, *p.spacing_mm);
  if (p.gaussian_mm > 0) out = gaussian_smooth(out, p.gaussian_mm);
  if (p.diffusion_iterations > 0) out = anisotropic_diffusion(out, p.diffusion_iterations);
  return out;
}

}  // namespace heartmesh
