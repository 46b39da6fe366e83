// The geometry of a stack of 2-D slices (a DICOM series) and its resampling onto a regular grid.
// ITK's series reader assumes evenly spaced slices stacked along their normal; a series with a
// missing slice, unevenly spaced slices or a gantry tilt (slices offset along their plane) would
// be read with a wrong geometry without a word. Private to the library (docs/DESIGN.md, "Input").
#pragma once

#include <string>
#include <vector>

#include "heartmesh/volume.h"

namespace heartmesh::io_detail {

/// One slice as the series states it: image position (the first pixel's centre, LPS mm).
struct SliceStack {
  Vec3 row, col;                  ///< direction cosines of the pixel rows and columns (unit)
  double row_mm = 1, col_mm = 1;  ///< pixel spacing along row and col
  int64_t nx = 0, ny = 0;         ///< pixels per row, rows per slice
  std::vector<Vec3> positions;    ///< per slice, in the order of the pixel data
};

/// How a stack becomes a volume.
struct StackPlan {
  bool regular = true;        ///< evenly spaced along the normal, no tilt: read as it is
  Grid grid;                  ///< the regular grid (meaningful when !regular)
  std::vector<size_t> order;  ///< slices sorted along the normal
  std::vector<double> depth;  ///< their distance along the normal from the first (mm)
  std::string note;           ///< what was resampled and why (empty when regular)
};

/// Checks the stack and plans its volume. Throws InvalidInput naming the problem (`what` names
/// the series) for slices at one position (several phases in one series), a gap wider than 1.5
/// times the median spacing (a missing slice) and slices of different orientation elsewhere.
/// Spacings within 1 % of their median and a tilt shifting the last slice by less than half a
/// pixel are regular; otherwise the plan resamples onto the median spacing along the normal.
StackPlan plan_stack(const SliceStack& s, const std::string& what);

/// The stack's pixels (slice after slice in `s.positions`' order, each row after row) resampled
/// onto plan.grid: linear between the two slices around each voxel, bilinear within each slice;
/// `outside` where a slice does not cover the voxel (a tilted stack's corners).
Volume resample_stack(const SliceStack& s, const StackPlan& plan, const float* pixels, float outside);

}  // namespace heartmesh::io_detail
