// Which sides of the heart the contrast enhanced. Where only one side is (a left-heart-only
// injection timing, a right-heart phase), the other side's chambers are still there: lumens as
// wide as the enhanced side's, next to them, whose blood is dimmer than the blood-pool isovalue
// but brighter than soft tissue. docs/plausibility.md, "Sides not enhanced".
#pragma once

#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "heartmesh/geometry.h"
#include "heartmesh/surface.h"
#include "heartmesh/volume.h"

namespace heartmesh {

/// The heart sides a model holds: both, or one of them with the other not enhanced.
enum class EnhancedSides : int8_t { kBoth, kLeft, kRight };
std::string to_string(EnhancedSides s);  ///< "both", "left", "right"
/// Throws InvalidInput for another name.
EnhancedSides enhanced_sides_from_string(const std::string& s);

/// A lumen of dim blood next to the heart (find_dim_side).
struct DimSide {
  bool found = false;
  double level_hu = 0;                    ///< the dim blood's histogram peak (IsovalueChoice::dim_mode)
  double band_lo_hu = 0;                  ///< the dim region: smoothed CT in [band_lo_hu, isovalue)
  double core_radius_mm = 0;              ///< a lumen core: points this far inside the region
  double core_ml = 0, heart_core_ml = 0;  ///< the dim region's and the heart's lumen cores
  Vec3 centroid{}, heart_centroid{};      ///< of the two cores (mm, LPS)
  /// The enhanced side (kLeft or kRight) when found: the heart's side away from the dim lumen.
  EnhancedSides enhanced = EnhancedSides::kBoth;
  nlohmann::json to_json() const;
};

/// Looks for a side not enhanced beside the heart's compartments (`heart`: label map on the CT's
/// grid, nonzero = a compartment). The dim region is the smoothed CT between the midpoint of the
/// tissue peak and the dim peak (the boundary of a lumen at the dim level, as the isovalue is for
/// the bright one) and the isovalue, on blocks of about a quarter of `core_radius_mm` (block
/// means). Its lumen core (points at least `core_radius_mm` inside it: the connected parts of it
/// that come within two core radii of the heart, as a chamber beyond a septum does) is a heart side when each of the
/// two cores holds at least kSeparatePoolShare of them together (the two halves of a heart hold chambers of
/// comparable size; the myocardium, a shell, has no core; an organ beside the heart, such as the liver at the
/// dim blood's intensity, dwarfs the heart's core). The enhanced side is the one the heart lies on as seen from the dim
/// core: the left heart lies left-posterior of the right (LPS +x +y). `levels` is the CT's auto_isovalue(): its tissue
/// and dim peaks.
DimSide find_dim_side(const Volume& ct, const LabelMap& heart, const IsovalueChoice& levels, double isovalue,
                      double core_radius_mm);

}  // namespace heartmesh
