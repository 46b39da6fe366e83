// The ventricles as a simulation model: the wall mesh's LV and RV tetrahedra as a mesh of their
// own, with rule-based fibres (Bayer, Blake, Plank, Trayanova 2012, the LDRB method) and
// ventricular coordinates (after Bayer et al. 2018), from Laplace-Dirichlet problems (laplace.h).
// docs/fibres.md states the rules, the conventions and what they are checked on.
#pragma once

#include <cstdint>
#include <vector>

#include "heartmesh/geometry.h"
#include "heartmesh/stuff.h"

namespace heartmesh {

/// Surface tag of the ventricles' base where it is no annulus (valves.h, 41-44): a cut, or the
/// wall of a compartment no valve of the ventricle opens to; clear of the endocardium (11-16),
/// the epicardium (20) and the valve planes (31-34).
constexpr int16_t kBaseTag = 35;
/// Surface tag of the RV endocardium's septal part (the septum's face in the RV): RV endocardium
/// from which a ray into the wall meets the LV endocardium before the epicardium. With the rest of the RV endocardium
/// (11 + 1) it is the RV's endocardial boundary of the Laplace problems.
constexpr int16_t kRvSeptumTag = 36;
/// The base: kBaseTag and the annuli's tags 41-44.
constexpr bool is_base_tag(int tag) { return tag == kBaseTag || (tag >= 41 && tag <= 44); }

/// Helix (alpha) and sheet (beta) angles, degrees, at the endocardium and the epicardium; the
/// defaults are Bayer et al. 2012's.
struct FibreAngles {
  double alpha_endo = 40, alpha_epi = -50, beta_endo = -65, beta_epi = 25;
};

struct FibreRules {
  FibreAngles angles;
  /// The apicobasal direction of the fibres' frame: the LV's long axis made tangent to the wall
  /// (the helix angle as imaging measures it), turning to the apicobasal gradient within 30
  /// degrees of the apex's normal; false: the apicobasal gradient everywhere (Bayer 2012).
  bool long_axis = true;
};

/// A local frame of the myocardium: fibre, sheet and sheet-normal, orthonormal and right-handed.
struct FibreFrame {
  Vec3 fibre, sheet, normal;
};

/// The apicobasal direction at a point of the wall whose transmural direction is given: the long
/// axis made tangent (orthogonal to the transmural direction), blended into the apicobasal
/// gradient's tangent part where the axis is within 30 degrees of the transmural direction;
/// the gradient's alone for a zero long axis.
Vec3 apicobasal_direction(const Vec3& long_axis, const Vec3& grad_psi, const Vec3& transmural);

/// The LDRB frame at one point, from the Laplace solutions there and their gradients:
/// phi_lv (1 on the LV endocardium, 0 on the RV endocardium and the epicardium), phi_rv (1 on the
/// RV endocardium), phi_epi = 1 - phi_lv - phi_rv, and psi (0 at the apex, 1 at the base).
/// Where phi_rv's gradient vanishes (a left ventricle alone) the RV's frame is not used. The
/// apicobasal direction is apicobasal_direction(long_axis, grad_psi, each transmural direction).
FibreFrame ldrb_frame(double phi_lv, double phi_rv, double phi_epi, const Vec3& long_axis, const Vec3& grad_psi,
                      const Vec3& grad_lv, const Vec3& grad_rv, const Vec3& grad_epi, const FibreAngles& angles);

/// The frame with axes (circumferential, apicobasal, transmural) from the apicobasal and the
/// transmural directions (Bayer 2012's axis, with the apicobasal direction made orthogonal to
/// the transmural one rather than the other way round), turned by alpha about the transmural axis and
/// then by beta about the fibre (its orient): the fibre is the turned circumferential axis, the
/// sheet the turned transmural axis (so that with beta = 0 the sheets are radial).
FibreFrame oriented_frame(const Vec3& apicobasal, const Vec3& transmural, double alpha_deg, double beta_deg);

/// Interpolates two frames as rotations, t from 0 (a) to 1 (b), after turning a by the half
/// turn about one of its axes that brings it closest to b (the frames' symmetry; Bayer 2012's
/// bislerp).
FibreFrame bislerp(const FibreFrame& a, const FibreFrame& b, double t);

/// The helix angle of a fibre on a wall whose outward normal is n: the angle from the
/// circumferential direction (long axis x n) towards the long axis made tangent, degrees in
/// (-90, 90] (a fibre's sign is arbitrary). The angle imaging measures, and alpha of the rule.
double helix_angle_deg(const Vec3& fibre, const Vec3& n, const Vec3& long_axis);

struct VentricleSolveStats {
  int transmural_iterations = 0, apicobasal_iterations = 0;
  double transmural_residual = 0, apicobasal_residual = 0;
};

/// The ventricles' model.
struct Ventricles {
  /// The wall's tetrahedra labelled LV or RV (the largest face-connected part); boundary
  /// triangles tagged 11 (LV endocardium), 12 (RV endocardium), 20 (epicardium), the base:
  /// the annuli 41-44 (valves.h) against the LA, RA, AO and PA walls, kBaseTag elsewhere.
  TetMesh mesh;
  std::vector<int32_t> boundary_tet;  ///< per boundary triangle: its tetrahedron
  std::vector<int32_t> wall_vertex;   ///< per vertex: its index in the wall mesh
  std::vector<int32_t> wall_tet;      ///< per tetrahedron: its index in the wall mesh
  /// Laplace solutions per vertex (see ldrb_frame).
  std::vector<double> phi_lv, phi_rv, phi_epi, psi;
  /// Ventricular coordinates per vertex: transmural 0 on the endocardium to 1 on the epicardium
  /// (0.5 in the septum's middle), apicobasal 0 at the apex to 1 at the base, rotational in
  /// (-pi, pi] about the LV's long axis (0 towards the septum), ventricle -1 LV, +1 RV.
  std::vector<double> transmural, apicobasal, rotational;
  std::vector<int8_t> ventricle;
  /// Per tetrahedron, at its centroid.
  std::vector<Vec3> fibre, sheet;
  int32_t apex = -1;       ///< the LV's apex vertex (epicardial)
  Vec3 long_axis{};        ///< unit, from the apex towards the base's centre
  double dropped_mm3 = 0;  ///< ventricle-labelled wall outside the kept part
  VentricleSolveStats stats;
};

/// The ventricles' model of a wall mesh whose tetrahedra carry compartment labels and whose
/// boundary is tagged endocardium (10 + k) or epicardium (20); boundary faces with other tags
/// and faces against the wall's other tetrahedra are the base. EmptyResult when the wall has no
/// LV tetrahedra or the ventricles have no endocardium, epicardium or base.
Ventricles ventricles(const TetMesh& wall, const FibreRules& rules = {});

}  // namespace heartmesh
