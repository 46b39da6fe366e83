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
  /// Non-empty: the scan must be refused, with an error line holding this text (a DICOM series
  /// with a missing slice).
  std::string refused;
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
  /// The scan as a DICOM series, to be written and read back through the series reader (`ct` is
  /// then unset): the slices' pixels (the grid's first two axes are their rows and columns) and
  /// each slice's image position.
  struct DicomSeries {
    Volume slices;
    std::vector<Vec3> positions;
  };
  std::optional<DicomSeries> dicom;
};

/// The variant made from the data in `data` (../shared/data). `small`: the source's label map
/// sampled at twice its spacing first (a quick version for the test suite). Throws IoError when
/// the source is absent.
Scan make(const VariantDef& v, const std::filesystem::path& data, bool small);

/// A CT as a DICOM series of one kind: "dicom-tilt" a gantry tilted by 20 degrees (slice planes
/// turned about the CT's first axis, stacked along its third, as the table moves),
/// "dicom-uneven" slices 0.9, 1.0 and 1.1 times the CT's spacing apart in turn,
/// "dicom-missing-slice" the CT's slices without the middle one. Values are sampled trilinearly
/// (clamped to the CT's edge).
Scan::DicomSeries dicom_series(const Volume& ct, const std::string& kind);

/// Whether the source of the variant is in `data`.
bool source_present(const VariantDef& v, const std::filesystem::path& data);

}  // namespace heartmesh::variants
