// The check that closes every run that names compartments: what the model holds and whether it
// is plausible as a heart. Per compartment a status (found; absent; cut by the field of view, with
// the borders it touches); then checks of the compartments' volumes against anatomical ranges,
// of the chambers' extent against the heart's size, and of their layout against the patient
// axes. A partial model (a chamber absent or cut by the scan's border, any compartment absent) or
// an implausible one is still written, with one warning per finding in the summary, and the CLI
// exits with kExitPartialOrImplausible (docs/plausibility.md gives the ranges and their sources).
#pragma once

#include <array>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "heartmesh/labels.h"
#include "heartmesh/volume.h"

namespace heartmesh {

/// The CLI's exit code for a model that was written but is partial or failed a plausibility
/// check: distinct from the error codes (error.h: 1, 3-7) and from CLI11's (100 and above).
inline constexpr int kExitPartialOrImplausible = 8;

struct CompartmentStatus {
  enum Kind { kFound, kAbsent, kCutByFieldOfView };
  Kind kind = kAbsent;
  std::vector<std::string> borders;  ///< for kCutByFieldOfView: "superior", "left", ...
  double volume_ml = 0;
  Vec3 centroid{};           ///< mm, LPS
  std::string name() const;  ///< "found", "absent", "cut by the field of view"
};

struct PlausibilityFinding {
  std::string check;    ///< "volume", "ratio", "extent", "connection", "layout"
  std::string message;  ///< one line
};

struct Plausibility {
  std::array<CompartmentStatus, 7> status{};  ///< index = label (kLV .. kPA used)
  std::vector<PlausibilityFinding> implausible;
  /// A chamber absent or cut by the field of view, or a great vessel absent.
  bool partial() const;
  /// One line per absent or cut compartment that makes the model partial, then per finding.
  std::vector<std::string> warnings() const;
  nlohmann::json to_json() const;
};

/// Checks the compartments of a label map on the CT's grid (the run's labels.nii.gz).
Plausibility check_plausibility(const LabelMap& labels);

}  // namespace heartmesh
