// The blood mesh's caps: where the model's blood ends but the scan's does not. Where a vein, an
// arch vessel or a branch was cut off the model, the scan beyond the blood mesh's boundary is
// still blood; where the field of view cuts the blood, the scan ends there. Each face-connected
// group of such boundary triangles is one inlet or outlet of the model (issue 21): the
// pulmonary veins' mouths in the LA, the venae cavae in the RA, the aorta's outlets, the PA's
// branches, and the scan's cuts.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "heartmesh/stuff.h"
#include "heartmesh/volume.h"

namespace heartmesh {

/// Surface tags of the caps: kFirstCapTag + i for the i-th cap (largest first), clear of every
/// other tag (tags.json).
constexpr int16_t kFirstCapTag = 101;

struct Cap {
  int16_t compartment = 0;    ///< the compartment whose blood it closes (its tetrahedra's label)
  bool border = false;        ///< cut by the scan's field of view (else: a vessel cut off)
  std::vector<size_t> faces;  ///< indices into the mesh's boundary
  double area_mm2 = 0;
  double disc_area_mm2 = 0;   ///< the magnitude of the faces' vector area: the opening's
  Vec3 centroid{}, normal{};  ///< area-weighted; unit, outward
  std::string anatomy;        ///< what it opens to, by position (name_caps); empty before
};

/// The caps of a blood mesh whose boundary is tagged by compartment (endocardium 10 + k): the
/// atria's and the great arteries' boundary triangles (a ventricle has no vessel: one cut off
/// against its wall is a side contact) whose outward points at 0.75 and 1.5 voxels (`voxel_mm`) both lie in a
/// vessel cut off the model (`cut` > 0: the segmentation's own cut; the vessel goes on beyond the
/// compartment), or one of which lies outside the scan (its border). Grouped by shared edges
/// among triangles of one compartment and kind; groups under four voxel faces of area are
/// dropped. Largest first. `scan` is the CT's grid; `cut` on any grid, or null where the run
/// has no cut vessels (only the border's caps are found then).
std::vector<Cap> blood_caps(const TetMesh& blood, const Grid& scan, const LabelMap* cut, double voxel_mm);

/// Each cap's `anatomy`, by where it lies relative to its compartment's blood (patient LPS: +x
/// left, +z superior) and which way it faces:
/// - LA: pulmonary veins, left or right of the LA's centroid, and on each side from the top:
///   "superior", "inferior" (two), "superior", "middle", "inferior" (three), numbered beyond;
/// - RA: the largest facing up (outward normal z > 0.5) the superior vena cava, the largest
///   facing down (z < -0.5) the inferior vena cava, any other "a vein into the RA";
/// - AO: the largest facing down the descending aorta; at the scan's top border, caps facing up
///   at least 3/4 as wide as the aortic root (`aortic_root_mm`, the aortic valve plane's
///   diameter; 0: the widest cap's) are its limbs (the field of view cuts below the arch): the most anterior the
///   ascending aorta, the most posterior the descending aorta, a single one "aorta"; the other caps facing up "arch
///   branch k (right to left)", any other "aortic branch";
/// - PA: left or right of the PA's centroid: "left pulmonary artery", "right pulmonary artery",
///   or, where a side has more caps, "left pulmonary artery branch k" (largest first).
/// A cap at the scan's border adds "(scan border)".
void name_caps(std::vector<Cap>& caps, const TetMesh& blood, double aortic_root_mm = 0);

}  // namespace heartmesh
