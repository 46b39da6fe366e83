// Partial-volume blur and reproducible noise for synthetic CTs.
#pragma once

#include <cstdint>

#include "heartmesh/volume.h"

namespace heartmesh::phantom {

/// Standard normal variate from a counter-based hash of (seed, index): the same value for a voxel
/// whatever the thread that computes it.
double gaussian(uint64_t seed, uint64_t index);
/// Gaussian blur with sigma in mm (ITK recursive Gaussian, spacing-aware), then additive noise.
void blur_and_noise(Volume& v, double blur_mm, double noise_hu, uint64_t seed);

}  // namespace heartmesh::phantom
