// Agreement of a model's compartments with reference segmentations: Dice per compartment, the
// share of each named compartment that lies in its true counterpart (a compartment with less
// than half of its voxels there is named wrongly), and which compartments the reference lacks.
// References are label maps in any numbering (a mapping names their labels) or single masks,
// on any grid; they are compared on their own grid, the model's labels sampled at the nearest
// voxel. Optionally only the reference voxels at or above an intensity of the CT count (the
// contrast-bright part of a reference that includes unenhanced blood).
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "heartmesh/volume.h"

namespace heartmesh {

/// Which compartment each reference label stands for (reference label -> kLV .. kPA).
using ReferenceMapping = std::map<int, int16_t>;

/// A named mapping ("heartmesh": 1-6 as ours; "mmwhs": the challenge's 500 LV, 600 RV, 420 LA,
/// 550 RA, 820 AO, 850 PA; "totalsegmentator": 3 LV, 5 RV, 2 LA, 4 RA, 6 AO, 7 PA, which is also
/// the numbering of the MM-WHS template in ../shared/data) or an explicit list "500=LV,600=RV".
/// Throws InvalidParameter for an unknown name or a malformed entry.
ReferenceMapping reference_mapping(const std::string& spec);

struct CompartmentAgreement {
  int64_t ours = 0;       ///< reference-grid voxels our label map gives this compartment
  int64_t reference = 0;  ///< reference voxels of this compartment
  int64_t both = 0;
  bool in_reference = false;  ///< the reference holds this compartment at all
  double dice() const { return ours + reference > 0 ? 2.0 * double(both) / double(ours + reference) : 0.0; }
  /// Share of our compartment inside its reference counterpart (1 when ours is empty).
  double inside() const { return ours > 0 ? double(both) / double(ours) : 1.0; }
};

struct Evaluation {
  std::array<CompartmentAgreement, 7> compartments{};  ///< index = label (1 .. 6 used)
  /// Compartments named wrongly: ours holds voxels, less than half of them in the counterpart.
  std::vector<int16_t> misnamed() const;
  nlohmann::json to_json() const;
};

struct EvaluateOptions {
  const Volume* ct = nullptr;  ///< with min_hu: reference voxels darker than min_hu do not count
  double min_hu = -std::numeric_limits<double>::infinity();
};

/// Adds the agreement with one reference label map (labels named by `mapping`; others ignored).
void evaluate_against(const LabelMap& ours, const LabelMap& reference, const ReferenceMapping& mapping,
                      const EvaluateOptions& options, Evaluation& into);
/// Adds the agreement with one reference mask (nonzero voxels) of compartment `label`.
void evaluate_mask(const LabelMap& ours, const LabelMap& mask, int16_t label, const EvaluateOptions& options,
                   Evaluation& into);

}  // namespace heartmesh
