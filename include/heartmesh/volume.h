// Volumes on a regular grid in the scanner's frame, and reading/writing them.
//
// A voxel (i, j, k) has its centre at   p = origin + direction * (spacing ⊙ (i, j, k))
// in millimetres, patient LPS, exactly as ITK defines it. Values are stored with i fastest.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "heartmesh/geometry.h"

namespace heartmesh {

/// Grid geometry shared by every volume: size in voxels, spacing (mm), origin (mm, LPS; the centre
/// of voxel 0,0,0) and direction (columns = unit vectors of the voxel axes in LPS).
struct Grid {
  std::array<int64_t, 3> size{0, 0, 0};
  Vec3 spacing{1, 1, 1};
  Vec3 origin{0, 0, 0};
  Mat3 direction{};

  int64_t voxel_count() const { return size[0] * size[1] * size[2]; }
  int64_t index(int64_t i, int64_t j, int64_t k) const { return i + size[0] * (j + size[1] * k); }
  /// Physical (mm, LPS) position of a continuous index.
  Vec3 to_physical(const Vec3& ijk) const;
  /// Continuous index of a physical point (inverse of to_physical).
  Vec3 to_index(const Vec3& p) const;
  /// Matrix M with physical = origin + M * ijk (direction times diag(spacing)).
  Mat3 index_to_physical() const;
  /// Volume of one voxel in mm³.
  double voxel_volume() const { return spacing.x * spacing.y * spacing.z; }
  bool same_geometry(const Grid& o, double tol = 1e-6) const;

  /// The voxel whose centre is nearest to p (halves round away from zero); may lie outside.
  std::array<int64_t, 3> nearest_voxel(const Vec3& p) const {
    const Vec3 q = to_index(p);
    return {std::lround(q.x), std::lround(q.y), std::lround(q.z)};
  }
  bool contains(const std::array<int64_t, 3>& v) const {
    return v[0] >= 0 && v[1] >= 0 && v[2] >= 0 && v[0] < size[0] && v[1] < size[1] && v[2] < size[2];
  }
  /// nearest_voxel moved into the grid along each axis (the border voxel beyond the grid).
  std::array<int64_t, 3> nearest_voxel_clamped(const Vec3& p) const {
    std::array<int64_t, 3> v = nearest_voxel(p);
    for (int a = 0; a < 3; ++a)
      v[static_cast<size_t>(a)] = std::clamp<int64_t>(v[static_cast<size_t>(a)], 0, size[static_cast<size_t>(a)] - 1);
    return v;
  }
};

/// A scalar image on a Grid. CT volumes hold Hounsfield units as float.
template <class T>
struct Image {
  Grid grid;
  std::vector<T> data;  ///< grid.voxel_count() values, i fastest

  Image() = default;
  explicit Image(const Grid& g, T fill = T{}) : grid(g), data(static_cast<size_t>(g.voxel_count()), fill) {}
  T& at(int64_t i, int64_t j, int64_t k) { return data[static_cast<size_t>(grid.index(i, j, k))]; }
  const T& at(int64_t i, int64_t j, int64_t k) const { return data[static_cast<size_t>(grid.index(i, j, k))]; }
  const T& at(const std::array<int64_t, 3>& v) const { return at(v[0], v[1], v[2]); }
  /// The value of the voxel nearest to p (mm); beyond the grid, of the border voxel.
  T at_point(const Vec3& p) const { return at(grid.nearest_voxel_clamped(p)); }
  /// The value of the voxel nearest to p (mm), or `outside` when that voxel is not in the grid.
  T at_point_or(const Vec3& p, T outside) const {
    const std::array<int64_t, 3> v = grid.nearest_voxel(p);
    return grid.contains(v) ? at(v) : outside;
  }
};

using Volume = Image<float>;      ///< CT in HU, distance fields in mm
using LabelMap = Image<int16_t>;  ///< 0 = background; meaning of other labels documented per use

/// Reads a 3-D volume: .nii, .nii.gz, .nrrd, .nhdr, .mha, .mhd, or a directory holding one DICOM
/// series (slices ordered by image position, not by file name). Throws IoError on a missing,
/// unknown, corrupt or truncated file and InvalidInput on an image that is not 3-D. A DICOM series
/// is checked slice by slice: slices at one position or a missing slice (a gap of 1.5 spacings)
/// are refused (InvalidInput); unevenly spaced or tilted slices (gantry tilt) are resampled onto
/// a regular grid along their normal, and a line saying so is appended to `notes`.
Volume read_volume(const std::filesystem::path& path, std::vector<std::string>* notes = nullptr);
LabelMap read_label_map(const std::filesystem::path& path);

/// Writes by extension: .nii, .nii.gz, .nrrd, .mha, .mhd, and VolRover's .rawiv (float).
/// Written to a temporary name first and renamed, so a failure leaves no file behind.
void write_volume(const Volume& v, const std::filesystem::path& path);
void write_label_map(const LabelMap& v, const std::filesystem::path& path);
/// Writes a CT as scanners store it: int16, values rounded to whole HU (clamped to the int16
/// range). Half the size of float and faster to read back; .rawiv (float only) stays float.
void write_ct_int16(const Volume& v, const std::filesystem::path& path);

/// Writes a DICOM series (one int16 CT file per slice) into a new directory. `file_order[k]` is
/// the number in the file name of slice k (default: k), so a test can name files out of order
/// and check that reading sorts slices by position. `positions[k]`, when given, is slice k's image
/// position in place of the grid's (a tilted or unevenly spaced series; the orientation stays the
/// grid's first two axes).
void write_dicom_series(const Volume& v, const std::filesystem::path& dir, const std::vector<int>& file_order = {},
                        const std::vector<Vec3>& positions = {});

/// Values at the minimum and maximum.
std::pair<float, float> value_range(const Volume& v);

}  // namespace heartmesh
