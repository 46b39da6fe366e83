// A synthetic cardiac CT with exact truth, and CTs made from real label maps.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <string>

#include "heartmesh/labels.h"
#include "heartmesh/volume.h"

namespace heartmesh {

/// The phantom's field of view is the seed's: 512 x 512 x 368 voxels of 0.439 x 0.439 x 0.5 mm,
/// i.e. 224.8 x 224.8 x 184 mm, centred on (0, 20, 0) mm LPS. `size` sets the voxel counts over
/// that fixed field of view (spacing = FOV / size). Anatomy, in patient LPS: LV left-posterior-
/// inferior, RV anterior-right wrapping the LV (crescent), LA posterior-superior, RA right,
/// aortic arch over the LA descending beside the spine, pulmonary trunk anterior-left with its
/// bifurcation; valve openings join atria to ventricles and ventricles to vessels; the myocardium
/// has a known thickness per compartment; spine, sternum and ribs, tapering thin vessels and a
/// thin left-right bridge are the clutter; lungs and air surround it.
struct PhantomParams {
  std::array<int64_t, 3> size{160, 160, 131};        ///< voxels; presets via phantom_size()
  double blur_mm = 0.6;                              ///< Gaussian partial-volume blur, sigma in mm (0 = none)
  double noise_hu = 15;                              ///< Gaussian noise, sigma in HU (0 = none)
  uint64_t seed = 1;                                 ///< noise seed; the result does not depend on threads
  double hu_blood_left = 420, hu_blood_right = 360;  ///< contrast blood, arterial phase
  double hu_myocardium = 120, hu_soft = 40, hu_lung = -800, hu_air = -1000;
  double hu_bone = 1100, hu_bone_cancellous = 300;  ///< cortex (outer 2 mm) and interior
  /// Wall thickness per compartment in mm (index = label 1..6; entry 0 unused).
  std::array<double, 7> wall_mm{0, 10, 4, 2, 2, 2.5, 2};
};

/// Named sizes: "tiny" 64x64x52, "small" 160x160x131, "medium" 256x256x184, "seed" 512x512x368.
std::array<int64_t, 3> phantom_size(const std::string& name);

struct Phantom {
  Volume ct;        ///< HU
  LabelMap labels;  ///< truth, heartmesh numbering (labels.h), sampled at voxel centres
};

Phantom make_phantom(const PhantomParams& p);
/// Grid of the phantom for the given voxel counts.
Grid phantom_grid(const std::array<int64_t, 3>& size);
/// Truth label of a physical point (mm, LPS) — the analytic definition the label map samples.
int16_t phantom_label_at(const PhantomParams& p, const Vec3& x);
/// Exact volume (mL) of each heart label (1-7) inside the field of view, by adaptive integration
/// of phantom_label_at over the heart's box (cells of `cell_mm`, cells whose corners and centre
/// disagree refined `levels` times). The LV is a pure ellipsoid with closed form 4/3 pi a b c,
/// which tests use to validate the integration. Other labels in the result cover the heart box only.
std::map<int, double> phantom_label_volumes(const PhantomParams& p, double cell_mm = 2.0, int levels = 3);
/// Semi-axes (mm) of the LV blood ellipsoid.
Vec3 phantom_lv_semi_axes();

/// Turns a label map into a CT: each voxel gets hu[label] (labels missing from the table get
/// hu_default), then Gaussian blur (sigma in mm) and noise (sigma in HU, seeded).
struct FromLabelsParams {
  std::map<int, double> hu;  ///< label -> HU
  double hu_default = 40;
  double blur_mm = 0.6;
  double noise_hu = 25;
  uint64_t seed = 1;
};
/// The table for shared/data/mmwhs-labels (MM-WHS numbering): blood labels 2-7 at 380 HU,
/// myocardium (1) at 110 HU, everything else soft tissue at 40 HU.
FromLabelsParams mmwhs_ct_params();
/// Parses "0=40,1=110,2=380" (label=HU pairs; "default=40" sets hu_default).
void parse_hu_table(const std::string& text, FromLabelsParams& p);
Volume ct_from_labels(const LabelMap& labels, const FromLabelsParams& p);

}  // namespace heartmesh
