#include "heartmesh/preprocess.h"

#include <itkCurvatureAnisotropicDiffusionImageFilter.h>
#include <itkLinearInterpolateImageFunction.h>
#include <itkResampleImageFilter.h>
#include <itkSmoothingRecursiveGaussianImageFilter.h>

#include "heartmesh/error.h"
#include "io/itk_convert.h"

namespace heartmesh {

using ItkF = itk::Image<float, 3>;

Volume crop(const Volume& v, const std::array<int64_t, 6>& r) {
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
  Volume c(out);
  for (int64_t k = 0; k < out.size[2]; ++k)
    for (int64_t j = 0; j < out.size[1]; ++j)
      for (int64_t i = 0; i < out.size[0]; ++i) c.at(i, j, k) = v.at(i + r[0], j + r[2], k + r[4]);
  return c;
}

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
  auto f = itk::ResampleImageFilter<ItkF, ItkF>::New();
  f->SetInput(itkconv::to_itk(v));
  auto ref = ItkF::New();
  itkconv::set_geometry<float>(ref.GetPointer(), out);
  f->SetUseReferenceImage(true);
  f->SetReferenceImage(ref);
  f->SetInterpolator(itk::LinearInterpolateImageFunction<ItkF, double>::New());
  f->SetDefaultPixelValue(value_range(v).first);
  f->Update();
  return itkconv::from_itk<float, float>(f->GetOutput());
}

Volume gaussian_smooth(const Volume& v, double sigma_mm) {
  if (!(sigma_mm > 0)) throw InvalidParameter("Gaussian sigma must be > 0 mm");
  auto f = itk::SmoothingRecursiveGaussianImageFilter<ItkF, ItkF>::New();
  f->SetInput(itkconv::to_itk(v));
  f->SetSigma(sigma_mm);
  f->Update();
  return itkconv::from_itk<float, float>(f->GetOutput());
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

Volume preprocess(const Volume& v, const PreprocessParams& p) {
  Volume out = p.crop ? crop(v, *p.crop) : v;
  if (p.spacing_mm) out = resample(out, *p.spacing_mm);
  if (p.gaussian_mm > 0) out = gaussian_smooth(out, p.gaussian_mm);
  if (p.diffusion_iterations > 0) out = anisotropic_diffusion(out, p.diffusion_iterations);
  return out;
}

}  // namespace heartmesh
