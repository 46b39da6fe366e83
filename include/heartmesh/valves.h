// The valve planes of a labelled blood mesh: where blood passes from one compartment into the
// next, the faces shared by a tetrahedron of each (issue 21, anatomical surfaces). The four
// valves, with the compartments they join (upstream first): mitral LA -> LV, tricuspid RA -> RV,
// aortic LV -> AO, pulmonary RV -> PA.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "heartmesh/stuff.h"

namespace heartmesh {

/// Surface tags of the valve planes (the tag table: tags.h, tags.json): clear of the endocardium
/// (10 + compartment), the epicardium (20) and the blood labels of the combined mesh (20 + k).
constexpr int16_t kMitralTag = 31, kTricuspidTag = 32, kAorticTag = 33, kPulmonaryTag = 34;

/// Surface tags of the annuli: the faces where a ventricle's wall meets the wall of the atrium or
/// artery its valve opens to (the ventricles' base, fibres.h), 10 + the valve's tag.
constexpr int16_t kMitralAnnulusTag = 41, kTricuspidAnnulusTag = 42, kAorticAnnulusTag = 43, kPulmonaryAnnulusTag = 44;
/// The annulus tag between the walls of compartments a and b (either order): 0 where no valve
/// joins two different compartments.
int16_t annulus_tag(int16_t a, int16_t b);
/// The name of a valve tag (31-34: "mitral" ...) or an annulus tag (41-44: "mitral_annulus" ...),
/// empty for any other tag.
std::string valve_tag_name(int16_t tag);

/// A range of diameters (mm).
struct DiameterRange {
  double lo = 0, hi = 0;
  bool holds(double d) const { return d >= lo && d <= hi; }
};
/// The adult range of a valve's opening (31-34) as the diameter of a disc of its area, from a small
/// adult's annulus to a dilated one (docs/stuffing.md gives the figures and their sources).
/// Empty ({0, 0}) for any other tag.
DiameterRange anatomical_diameter_mm(int16_t valve_tag);

struct ValvePlane {
  const char* name = "";     ///< "mitral", "tricuspid", "aortic", "pulmonary"
  int16_t tag = 0;           ///< kMitralTag ...
  int16_t from = 0, to = 0;  ///< the compartments it joins, in the direction of flow
  /// The faces between a `from` and a `to` tetrahedron, oriented from `from` into `to`.
  std::vector<std::array<int32_t, 3>> faces;
  double area_mm2 = 0;  ///< of the faces
  /// The valve's opening: the magnitude of the faces' vector area (sum of area times unit
  /// normal), which is the area of the flat disc spanning the faces' rim, however jagged the
  /// faces between the tetrahedra are; 0 when no face.
  double disc_area_mm2 = 0;
  Vec3 centroid{};  ///< area-weighted, mm (patient LPS)
  Vec3 normal{};    ///< unit, the vector area's direction: from `from` into `to`
};

/// Whether blood passes between compartments a and b in a heart: within one, or through one of
/// the four valves (a pair in either order).
bool joined_by_a_valve(int16_t a, int16_t b);

/// The four valve planes of a mesh whose tet_labels are compartments (kLV .. kPA), in the order
/// mitral, tricuspid, aortic, pulmonary; a valve whose compartments do not touch has no faces.
std::vector<ValvePlane> valve_planes(const TetMesh& blood);

}  // namespace heartmesh
