// A point onto a level set of a volume (trilinear), for surfaces and meshes that follow it.
#pragma once

#include <optional>

#include "heartmesh/volume.h"

namespace heartmesh {

/// The end of the Newton steps x <- x - (v(x) - level) grad v / |grad v|^2 from p (v trilinear,
/// x clamped into the voxel centres' box): a point of {v = level}, near the closest one where the
/// level sets are near parallel. nullopt where the steps do not converge within 8 (a vanishing
/// gradient). Thread-safe.
std::optional<Vec3> newton_to_level(const Volume& v, double level, const Vec3& p);

}  // namespace heartmesh
