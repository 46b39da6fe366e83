// Scans of the kinds users bring, made with exact truth from the real label maps and the real CT
// in ../shared/data (SOURCE.md): resolution, field of view, contrast phase, anatomy, orientation
// and format, routine chest CT. Each variant is a CT and its truth; the pipeline's compartments
// are judged against the truth with heartmesh::evaluate (tests/variants_test.cpp, bench/variants.sh).
//
// Anatomy: "A" the MM-WHS template (mmwhs.nii.gz), "B" MM-WHS training case 1012, "C" a 0.355 mm
// network segmentation of MM-WHS test case 1; "R" the real CT angiogram with its reference masks.
// A label-map scan is synthesised as the project's MM-WHS CT is (blood 380 HU, myocardium 110,
// everything else 40; 0.6 mm blur, 25 HU noise), with the variant's change applied to the truth,
// the intensities or the grid.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "heartmesh/labels.h"
#include "heartmesh/volume.h"

namespace heartmesh::variants {

struct VariantDef {
  std::string name;
  std::string kind;         ///< resolution, field of view, contrast, anatomy, orientation, chest CT
  std::string description;  ///< what was changed, in one line
  /// Compartments the variant removes (not enhanced, not in the anatomy): the model must report
  /// them absent and give their label to nothing.
  std::vector<int16_t> absent;
  /// Every other truth compartment (0.85 for small hearts and thick slices; for the real CT, AO
  /// and PA against the references' voxels >= 250 HU).
  double min_dice = 0.90;
};

/// Every variant, in a fixed order.
const std::vector<VariantDef>& all();
const VariantDef& find(const std::string& name);  ///< throws InvalidParameter for an unknown name

struct Scan {
  Volume ct;
  /// Truth in heartmesh numbering (kLV .. kPA, kMyocardium), on its own grid (the grid of the
  /// source, or the variant's grid where the variant changed the anatomy or the field of view).
  LabelMap truth;
  /// For the real CT: the reference masks (AO, PA: judged on their voxels >= 250 HU; heart: the
  /// chambers must lie in it), and the CT they are judged on (the unmodified scan).
  std::optional<LabelMap> ref_aorta, ref_pa, ref_heart;
  std::optional<Volume> ref_ct;
};

/// The variant made from the data in `data` (../shared/data). `small`: the source's label map
/// sampled at twice its spacing first (a quick version for the test suite). Throws IoError when
/// the source is absent.
Scan make(const VariantDef& v, const std::filesystem::path& data, bool small);

/// Whether the source of the variant is in `data`.
bool source_present(const VariantDef& v, const std::filesystem::path& data);

}  // namespace heartmesh::variants
