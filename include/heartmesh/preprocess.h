// Preprocessing of CT volumes before the surface is extracted.
#pragma once

#include <array>
#include <optional>

#include "heartmesh/volume.h"

namespace heartmesh {

struct PreprocessParams {
  /// Crop to voxel index ranges [lo, hi) per axis (unset: no crop).
  std::optional<std::array<int64_t, 6>> crop;  ///< i0, i1, j0, j1, k0, k1
  /// Resample to this isotropic spacing in mm with linear interpolation (unset: keep).
  std::optional<double> spacing_mm;
  /// Gaussian denoising, sigma in mm (0 = none). Default 0.5 voxel-sized blur is chosen by the
  /// pipeline, not here.
  double gaussian_mm = 0;
  /// Edge-preserving curvature anisotropic diffusion iterations (0 = none).
  int diffusion_iterations = 0;
};

/// Crop to [lo, hi) voxel ranges (a CT or a label map); throws InvalidParameter for an empty or
/// out-of-range region.
template <class T>
Image<T> crop(const Image<T>& v, const std::array<int64_t, 6>& r);
/// Resample onto an isotropic grid of the given spacing covering the same physical box.
Volume resample(const Volume& v, double spacing_mm);
/// Resample onto any grid (linear interpolation, ITK); points outside v get `outside`.
Volume resample_onto(const Volume& v, const Grid& target, float outside);
/// Gaussian smoothing (sigma in mm).
Volume gaussian_smooth(const Volume& v, double sigma_mm);
/// Curvature anisotropic diffusion (edge-preserving), ITK's default conductance.
Volume anisotropic_diffusion(const Volume& v, int iterations);
/// For every voxel outside the mask (nonzero voxels), the Euclidean distance in mm to the nearest
/// mask voxel's centre; 0 in the mask (ITK's signed Maurer distance map, exact).
Volume distance_to_mask(const LabelMap& mask);
/// All of the above in the order crop, resample, denoise.
Volume preprocess(const Volume& v, const PreprocessParams& p);

}  // namespace heartmesh
