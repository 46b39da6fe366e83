// Clustering stable manifolds by the merge rule, and curation: keep the heart, drop the clutter,
// split the heart into its left and right parts.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <vector>

#include <nlohmann/json.hpp>

#include "heartmesh/flow.h"
#include "heartmesh/surface.h"
#include "heartmesh/volume.h"

namespace heartmesh {

/// THE merge rule (docs/DESIGN.md, "Merge rule"): clusters A and B, adjacent through a saddle of
/// value h_AB, merge iff max(hmax(A), hmax(B)) <= rho * h_AB — the pass between them is shallow
/// relative to the larger of the two maxima. hmax is the largest maximum of the whole cluster
/// grown so far (cluster by cluster), not of a single stable manifold. A larger rho merges more.
/// (The seed prints min{h(c1)/h(s), h(c2)/h(s)} >= rho, which contradicts its own text.)
bool should_merge(double hmax_a, double hmax_b, double saddle_h, double rho);

/// A partition of (a subset of) the in-manifolds into clusters.
struct Clustering {
  double rho = 0;
  std::vector<int32_t> cluster_of;  ///< per maximum: cluster id, -1 = not in the subset / out
  struct Cluster {
    double volume = 0;  ///< mm³
    double hmax = 0;    ///< largest maximum (mm)
    Vec3 centroid{};    ///< volume-weighted (mm, LPS)
    int64_t tet_count = 0;
    std::vector<int32_t> members;  ///< maxima, ascending
  };
  std::vector<Cluster> clusters;  ///< sorted by volume descending (ties by smallest member)
};

/// The saddle graph sorted once; clustering at any rho is then one union-find sweep.
class ManifoldHierarchy {
 public:
  /// `subset` (per maximum, optional): restrict to these in-manifolds.
  explicit ManifoldHierarchy(const FlowComplex& fc, std::vector<char> subset = {});
  Clustering cluster(double rho) const;
  const FlowComplex& flow() const { return fc_; }
  const std::vector<char>& subset() const { return subset_; }

 private:
  const FlowComplex& fc_;
  std::vector<char> subset_;
  std::vector<FlowComplex::Saddle> saddles_;  // within the subset, by h descending
};

/// A connected component of the initial surface, measured before anything is triangulated, so
/// that the flow need only be built for the components curation can keep (docs/DESIGN.md,
/// "Which components are triangulated").
struct SurfaceComponent {
  /// Enclosed volume (mm³). Where the component leaves the scan it is closed by the scan's border
  /// planes (exact for a component cut on one side of some axis); +infinity when it cannot be
  /// closed that way; negative for the surface of a cavity.
  double volume_mm3 = 0;
  Vec3 lo{}, hi{};  ///< bounding box (mm)
  int64_t triangles = 0;
};
/// Components by shared vertices, numbered as triangle_components() (0 = most triangles);
/// `of_triangle` receives each triangle's component. `grid` is the scan the surface came from.
std::vector<SurfaceComponent> surface_components(const SurfaceMesh& s, const Grid& grid,
                                                 std::vector<int32_t>& of_triangle);
/// The components to triangulate first: the most voluminous and every component inside its box
/// (its cavities and islands, which belong to its flow).
std::vector<char> first_components(const std::vector<SurfaceComponent>& c);
/// Adds every component that could hold a cluster of at least `kept_mm3` / 1.05 (curation keeps
/// clusters of that volume, and its plateau rule compares volumes within 5 %), and the
/// components inside the boxes of chosen ones. Returns whether `chosen` grew.
bool widen_components(const std::vector<SurfaceComponent>& c, double kept_mm3, std::vector<char>& chosen);

struct CurateParams {
  std::optional<double> rho_clean;  ///< unset: chosen automatically
  std::optional<double> rho_split;  ///< unset: chosen automatically
  /// Keep this many of the most voluminous clusters; unset: the largest, and the second where it
  /// is a separate blood pool of the heart (curate()).
  std::optional<int> keep_clusters;

  /// The recipe's "curate" section. from_json throws InvalidInput on unknown keys or bad values.
  nlohmann::json to_json() const;
  static CurateParams from_json(const nlohmann::json& j);
};

/// One row of the rho sweep behind the automatic choice (for the recipe and the report plot).
struct RhoSample {
  double rho;
  int64_t clusters;   ///< clusters of at least 1 % of the total in-volume
  double largest_ml;  ///< volume of the largest cluster
  double second_ml;   ///< volume of the second largest cluster
};

/// Curation's part of each maximum (Curation::part).
enum CurationPart : int8_t {
  kDiscardedPart = 0,  ///< discarded, or an out-manifold
  kLeftPart = 1,       ///< kept, left heart (LV, LA, AO)
  kRightPart = 2,      ///< kept, right heart (RV, RA, PA)
  kNeitherPart = 3,    ///< kept, in neither of the two largest clusters at rho_split
};

/// A separate pool is a heart half when it holds at least this share of the two pools together.
inline constexpr double kSeparatePoolShare = 0.2;

struct Curation {
  double rho_clean = 0, rho_split = 0;
  std::vector<RhoSample> clean_sweep, split_sweep;
  /// Per maximum: its CurationPart.
  std::vector<int8_t> part;
  /// Per maximum: in the hierarchy the clean sweep clustered (an in-manifold not set aside as bone).
  std::vector<char> swept;
  Clustering clean;       ///< clusters at rho_clean
  int kept_clusters = 1;  ///< the most voluminous clusters kept
  double kept_ml = 0, left_ml = 0, right_ml = 0, discarded_ml = 0;
  double bone_ml = 0;  ///< of discarded_ml: clusters set aside as bone (curate()'s `excluded`)
  /// Of kept_ml: great vessels beyond rho_clean kept with the heart (keep_great_vessels).
  double great_vessels_ml = 0;
  /// Per maximum of such a vessel: the kept atom it opens into (its side is that atom's, once
  /// that atom has one); -1 for every other maximum.
  std::vector<int32_t> opens_into;
};

/// Clusters at rho_clean, keeps the largest cluster (and, unless keep_clusters says otherwise, the
/// second where it is a separate pool of the heart: where the septa are resolved the left and
/// right pools do not touch; kept when it holds at least 20 % of the two together and its widest
/// lumen is at least half as wide as the first's, as a heart half's chambers are), re-clusters them at rho_split and
/// takes the two largest as left and right heart (left = the one further towards patient left + posterior, LPS +x +y).
/// `excluded` (per maximum, optional): in-manifolds curation must discard (bone the caller found).
/// Throws EmptyResult when no in-manifold exists or the split finds one part.
/// `vessel_admitted` (optional): whether a cluster (its maxima) may be kept as a great vessel
/// beyond rho_clean (the caller tells bone from blood by the CT); all are admitted without it.
using ClusterFilter = std::function<bool(const std::vector<int32_t>& members)>;
Curation curate(const FlowComplex& fc, const CurateParams& params, const std::vector<char>& excluded = {},
                const ClusterFilter& vessel_admitted = {});

/// Whether cluster `b` could be a heart half beside cluster `a` (a separate pool of the heart):
/// it holds at least kSeparatePoolShare of the two together and its widest lumen is at least half
/// as wide as a's, as a heart half's chambers are; clutter and vessels are narrower.
bool could_be_heart_half(const Clustering::Cluster& a, const Clustering::Cluster& b);

/// Outputs of curation as surfaces: the kept inner wall (faces between kept tetrahedra and the
/// rest, oriented out of the kept region, label 1 left / 2 right / 3 other), and the discarded
/// in-manifolds' boundary (label 0).
SurfaceMesh kept_surface(const FlowComplex& fc, const std::vector<int8_t>& part_of_maximum);
SurfaceMesh discarded_surface(const FlowComplex& fc, const std::vector<int8_t>& part_of_maximum);

/// A label map on `grid`: each voxel centre gets the value of the tetrahedron containing it,
/// `value_of_tet(t)` (0 = none); tetrahedra are scan-converted row by row, no point location
/// needed. A centre on a face shared by two labelled tetrahedra gets the larger value.
LabelMap rasterize_tets(const FlowComplex& fc, const Grid& grid, const std::vector<int16_t>& value_of_tet);

}  // namespace heartmesh
