// The check that closes every run that names compartments: what the model holds and whether it
// is plausible as a heart. Per compartment a status (found; absent; cut by the field of view, with
// the borders it touches); then checks of the compartments' volumes against anatomical ranges,
// of the chambers' extent against the heart's size, and of their layout against the patient
// axes. A partial model (a chamber absent or cut by the scan's border, any compartment absent) or
// an implausible one is still written, with one warning per finding in the summary, and the CLI
// exits with kExitPartialOrImplausible (docs/plausibility.md gives the ranges and their sources).
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "heartmesh/enhancement.h"
#include "heartmesh/labels.h"
#include "heartmesh/volume.h"

namespace heartmesh {

/// The CLI's exit code for a model that was written but is partial or failed a plausibility
/// check: distinct from the error codes (error.h: 1, 3-7) and from CLI11's (100 and above).
inline constexpr int kExitPartialOrImplausible = 8;

struct CompartmentStatus {
  enum Kind { kFound, kAbsent, kCutByFieldOfView, kNotEnhanced };
  Kind kind = kAbsent;
  std::vector<std::string> borders;  ///< for kCutByFieldOfView: "superior", "left", ...
  double volume_ml = 0;
  Vec3 centroid{};           ///< mm, LPS
  std::string name() const;  ///< "found", "absent", "cut by the field of view", "not enhanced"
};

struct PlausibilityFinding {
  std::string check;    ///< "volume", "ratio", "extent", "connection", "layout"
  std::string message;  ///< one line
  /// The compartment found wrong, where the check names one: the great artery of a "layout"
  /// finding that it does not rise above its ventricle (kAO, kPA). 0: none.
  int16_t subject = 0;
};

struct Plausibility {
  std::array<CompartmentStatus, 7> status{};  ///< index = label (kLV .. kPA used)
  EnhancedSides enhanced = EnhancedSides::kBoth;
  std::optional<double> dim_level_hu;  ///< the side not enhanced: its blood's histogram peak
  std::vector<PlausibilityFinding> implausible;
  /// A chamber absent, not enhanced or cut by the field of view, or a great vessel absent or not
  /// enhanced.
  bool partial() const;
  /// One line per absent or cut compartment that makes the model partial, then per finding.
  std::vector<std::string> warnings() const;
  nlohmann::json to_json() const;
};

/// Checks the compartments of a label map on the CT's grid (the run's labels.nii.gz). With one
/// side enhanced (enhancement.h), the other side's compartments that the map lacks are "not
/// enhanced" rather than absent; `dim_level_hu` (optional) is their blood's intensity.
Plausibility check_plausibility(const LabelMap& labels, EnhancedSides enhanced = EnhancedSides::kBoth,
                                std::optional<double> dim_level_hu = std::nullopt);

}  // namespace heartmesh
