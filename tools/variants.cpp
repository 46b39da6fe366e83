#include "variants.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <numbers>

#include "../src/phantom/noise.h"
#include "heartmesh/error.h"
#include "heartmesh/evaluate.h"
#include "heartmesh/preprocess.h"
#include "heartmesh/stuff.h"
#include "heartmesh/valves.h"

namespace heartmesh::variants {

namespace fs = std::filesystem;

namespace {

constexpr double kBloodHu = 380, kMyocardiumHu = 110, kSoftHu = 40;  // the project's MM-WHS CT
constexpr double kBlurMm = 0.6, kNoiseHu = 25;
constexpr double kUnenhancedHu = 150;  // blood without contrast mixed with a little: 100-200 HU
constexpr double kPadding = -2048;     // outside the reconstruction circle

// ---- the sources ----

/// The MM-WHS challenge's numbering (SOURCE.md) in ours.
LabelMap from_mmwhs_numbering(const LabelMap& m) {
  LabelMap out(m.grid);
  const ReferenceMapping map = reference_mapping("mmwhs");
  for (size_t v = 0; v < m.data.size(); ++v) {
    const int l = m.data[v];
    if (l == 205) out.data[v] = kMyocardium;
    const auto it = map.find(l);
    if (it != map.end()) out.data[v] = it->second;
  }
  return out;
}

LabelMap from_template_numbering(const LabelMap& m) {
  LabelMap out(m.grid);
  for (size_t v = 0; v < m.data.size(); ++v)
    out.data[v] = m.data[v] >= 1 && m.data[v] <= 7 ? from_totalsegmentator(m.data[v]) : int16_t{0};
  return out;
}

fs::path source_file(char anatomy, const fs::path& data) {
  switch (anatomy) {
    case 'A':
      return data / "mmwhs-labels/mmwhs.nii.gz";
    case 'B':
      return data / "mmwhs-labels/ct_train_1012_label.nii.gz";
    case 'C':
      return data / "mmwhs-labels/ct_test_1_predicted.nii.gz";
    default:
      return data / "cta-chest/ct.nii.gz";
  }
}

/// Every second voxel along each axis (the same voxel centres, twice the spacing).
template <class T>
Image<T> every_second(const Image<T>& m) {
  Grid g = m.grid;
  for (int a = 0; a < 3; ++a) g.size[static_cast<size_t>(a)] = (m.grid.size[static_cast<size_t>(a)] + 1) / 2;
  g.spacing = g.spacing * 2.0;
  Image<T> out(g);
  for (int64_t k = 0; k < g.size[2]; ++k)
    for (int64_t j = 0; j < g.size[1]; ++j)
      for (int64_t i = 0; i < g.size[0]; ++i) out.at(i, j, k) = m.at(2 * i, 2 * j, 2 * k);
  return out;
}

/// Calls f(p) with the physical point of every voxel of `m` holding one of `labels`.
template <class F>
void for_each_point_of(const LabelMap& m, const std::vector<int16_t>& labels, F&& f) {
  for (int64_t k = 0; k < m.grid.size[2]; ++k)
    for (int64_t j = 0; j < m.grid.size[1]; ++j)
      for (int64_t i = 0; i < m.grid.size[0]; ++i)
        if (std::find(labels.begin(), labels.end(), m.at(i, j, k)) != labels.end())
          f(m.grid.to_physical({double(i), double(j), double(k)}));
}

// ---- intensities ----

/// Blood HU of a compartment at a point (the variant's contrast).
using BloodHu = std::function<double(int16_t label, const Vec3& p)>;

/// A change to the synthesised intensities before the blur and noise (a device, its artefacts).
using BeforeBlur = std::function<void(Volume&)>;

// The tissue the label maps leave out (they hold the blood pools and the LV's myocardium), as a
// contrast CT shows it around the heart: the RV's free wall, myocardium kRvWallMm thick (a normal
// RV free wall is 3-5 mm); the thin wall of every other lumen, soft tissue kLumenWallMm thick (the
// atria's and great arteries' walls are 1-2 mm); beyond the walls fat (epicardial and
// mediastinal; the adipose window is -190 to -30 HU) out to kFatDepthMm from the structures;
// further out, soft tissue.
constexpr double kRvWallMm = 3.5, kLumenWallMm = 1.5, kFatDepthMm = 8, kFatHu = -100;

/// The HU of a voxel outside every labelled structure, `to_rv` and `to_any` mm from the RV and
/// from any labelled voxel.
double surrounding_hu(double to_rv, double to_any) {
  if (to_rv <= kRvWallMm) return kMyocardiumHu;
  if (to_any <= kLumenWallMm || to_any > kFatDepthMm) return kSoftHu;
  return kFatHu;
}

/// A label map's compartments touch wherever the annotator's boundaries meet, but in a heart two
/// pools meet only at a valve: elsewhere walls part them (the aortic root's against the outflow
/// tract and the RA, the septa). The voxels of a compartment with a 6-neighbour in another that
/// no valve joins it to are that wall (soft tissue), one voxel on each side.
std::vector<char> walls_between_pools(const LabelMap& truth) {
  const Grid& g = truth.grid;
  std::vector<char> wall(truth.data.size(), 0);
  for (int64_t k = 0; k < g.size[2]; ++k)
    for (int64_t j = 0; j < g.size[1]; ++j)
      for (int64_t i = 0; i < g.size[0]; ++i) {
        const int16_t l = truth.at(i, j, k);
        if (!is_compartment(l)) continue;
        const std::array<std::array<int64_t, 3>, 6> n{
            {{i - 1, j, k}, {i + 1, j, k}, {i, j - 1, k}, {i, j + 1, k}, {i, j, k - 1}, {i, j, k + 1}}};
        for (const auto& q : n) {
          if (q[0] < 0 || q[1] < 0 || q[2] < 0 || q[0] >= g.size[0] || q[1] >= g.size[1] || q[2] >= g.size[2]) continue;
          const int16_t m = truth.at(q[0], q[1], q[2]);
          if (is_compartment(m) && !joined_by_a_valve(l, m)) wall[static_cast<size_t>(g.index(i, j, k))] = 1;
        }
      }
  return wall;
}

Volume synthesise(const LabelMap& truth, const BloodHu& blood, const BeforeBlur& before_blur = {}, uint64_t seed = 1) {
  const std::vector<char> pool_wall = walls_between_pools(truth);
  LabelMap rv(truth.grid);
  for (size_t x = 0; x < truth.data.size(); ++x) rv.data[x] = truth.data[x] == kRV;
  const Volume to_rv = distance_to_mask(rv), to_any = distance_to_mask(truth);
  Volume ct(truth.grid);
  for (int64_t k = 0; k < truth.grid.size[2]; ++k)
    for (int64_t j = 0; j < truth.grid.size[1]; ++j)
      for (int64_t i = 0; i < truth.grid.size[0]; ++i) {
        const int16_t l = truth.at(i, j, k);
        float& v = ct.at(i, j, k);
        if (is_compartment(l) && pool_wall[static_cast<size_t>(truth.grid.index(i, j, k))])
          v = static_cast<float>(kSoftHu);
        else if (is_compartment(l))
          v = static_cast<float>(blood(l, truth.grid.to_physical({double(i), double(j), double(k)})));
        else if (l == kMyocardium)
          v = static_cast<float>(kMyocardiumHu);
        else
          v = static_cast<float>(surrounding_hu(to_rv.at(i, j, k), to_any.at(i, j, k)));
      }
  if (before_blur) before_blur(ct);
  phantom::blur_and_noise(ct, kBlurMm, kNoiseHu, seed);
  return ct;
}

// ---- a device ----

constexpr double kLeadHu = 2500, kLeadRadiusMm = 1.0;  // a pacing lead's conductor
// Metal streaks: bands alternating around the lead in each slice, +-kStreakHu at kStreakRefMm and
// falling as 1 / r out to kStreakMaxMm (the photon starvation and beam hardening of metal).
constexpr double kStreakHu = 250, kStreakRefMm = 3, kStreakMaxMm = 40;
constexpr int kStreakBands = 6;

Vec3 centroid_of(const LabelMap& m, int16_t label) {
  Vec3 c{};
  double n = 0;
  for_each_point_of(m, {label}, [&](const Vec3& p) { c += p, n += 1; });
  if (n == 0) throw InvalidParameter("variant: the anatomy has no " + std::string(label_name(label)));
  return c / n;
}

/// The voxel of `label` farthest from p.
Vec3 farthest_of(const LabelMap& m, int16_t label, const Vec3& p) {
  Vec3 best = p;
  double d = -1;
  for_each_point_of(m, {label}, [&](const Vec3& q) {
    if (norm(q - p) > d) d = norm(q - p), best = q;
  });
  return best;
}

double distance_to_segment(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double t = std::clamp(dot(p - a, ab) / std::max(dot(ab, ab), 1e-12), 0.0, 1.0);
  return norm(p - (a + ab * t));
}

/// Distance from p to a polyline through `path`.
template <size_t N>
double distance_to_path(const Vec3& p, const std::array<Vec3, N>& path) {
  double d = 1e300;
  for (size_t s = 0; s + 1 < N; ++s) d = std::min(d, distance_to_segment(p, path[s], path[s + 1]));
  return d;
}

/// Metal (kLeadHu) where `inside` holds, with streaks in every slice it crosses, radiating from
/// the slice's metal: each voxel's streak is taken from its nearest metal voxel (its distance
/// plus the lead's radius, as from a conductor's centre, and the direction from it), so a ring's
/// streaks start at the ring, not at its empty centre.
BeforeBlur metal(std::function<bool(const Vec3&)> inside) {
  return [inside = std::move(inside)](Volume& ct) {
    const Grid& g = ct.grid;
    const Vec3 u = g.direction.column(0), w = g.direction.column(1);  // the slice's axes
    for (int64_t k = 0; k < g.size[2]; ++k) {
      std::vector<Vec3> at;
      for (int64_t j = 0; j < g.size[1]; ++j)
        for (int64_t i = 0; i < g.size[0]; ++i) {
          const Vec3 p = g.to_physical({double(i), double(j), double(k)});
          if (inside(p)) ct.at(i, j, k) = static_cast<float>(kLeadHu), at.push_back(p);
        }
      if (at.empty()) continue;
      for (int64_t j = 0; j < g.size[1]; ++j)
        for (int64_t i = 0; i < g.size[0]; ++i) {
          float& v = ct.at(i, j, k);
          if (v >= kLeadHu) continue;
          const Vec3 p = g.to_physical({double(i), double(j), double(k)});
          Vec3 d{};
          double r = 1e300;
          for (const Vec3& m : at)
            if (norm(p - m) < r) r = norm(p - m), d = p - m;
          r += kLeadRadiusMm;
          if (r <= 2 * kLeadRadiusMm || r > kStreakMaxMm) continue;
          const double theta = std::atan2(dot(d, w), dot(d, u));
          v += static_cast<float>(kStreakHu * std::cos(kStreakBands * theta) * kStreakRefMm / r);
        }
    }
  };
}

/// A pacing lead as a transvenous one runs: down the superior vena cava (40 mm above the RA's
/// top), through the RA and the tricuspid valve to the RV's apex.
BeforeBlur pacing_lead(const LabelMap& truth) {
  const Vec3 ra = centroid_of(truth, kRA), rv = centroid_of(truth, kRV);
  const Vec3 apex = farthest_of(truth, kRV, ra);
  Vec3 top = farthest_of(truth, kRA, rv);
  top.z += 40;
  const std::array<Vec3, 4> path{top, ra, rv, apex};
  return metal([path](const Vec3& p) { return distance_to_path(p, path) <= kLeadRadiusMm; });
}

/// The voxels of label `a` with a 6-neighbour of label `b`: where the two meet.
std::vector<Vec3> interface_points(const LabelMap& m, int16_t a, int16_t b) {
  std::vector<Vec3> out;
  const Grid& g = m.grid;
  for (int64_t k = 1; k + 1 < g.size[2]; ++k)
    for (int64_t j = 1; j + 1 < g.size[1]; ++j)
      for (int64_t i = 1; i + 1 < g.size[0]; ++i)
        if (m.at(i, j, k) == a && (m.at(i - 1, j, k) == b || m.at(i + 1, j, k) == b || m.at(i, j - 1, k) == b ||
                                   m.at(i, j + 1, k) == b || m.at(i, j, k - 1) == b || m.at(i, j, k + 1) == b))
          out.push_back(g.to_physical({double(i), double(j), double(k)}));
  return out;
}

// A prosthetic aortic valve's sewing ring and frame: a metal band kRingHeightMm high and
// kRingThickMm thick around the annulus (the LV|AO interface's rim).
constexpr double kRingHeightMm = 4, kRingThickMm = 1.5;

BeforeBlur aortic_valve_prosthesis(const LabelMap& truth) {
  const std::vector<Vec3> rim = interface_points(truth, kLV, kAO);
  if (rim.empty()) throw InvalidParameter("variant: the anatomy's LV does not meet its aorta");
  Vec3 c{};
  for (const Vec3& p : rim) c += p;
  c = c / static_cast<double>(rim.size());
  // The valve's axis: from the annulus into the aortic root (the AO within 25 mm of it).
  Vec3 root{};
  double n = 0;
  for_each_point_of(truth, {kAO}, [&](const Vec3& p) {
    if (norm(p - c) < 25) root += p, n += 1;
  });
  const Vec3 axis = normalized(root / n - c);
  double radius = 0;
  for (const Vec3& p : rim) radius = std::max(radius, norm((p - c) - axis * dot(p - c, axis)));
  return metal([c, axis, radius](const Vec3& p) {
    const double h = dot(p - c, axis), r = norm((p - c) - axis * h);
    return std::abs(h) <= 0.5 * kRingHeightMm && r >= radius - kRingThickMm && r <= radius;
  });
}

// Bone and an organ beside the heart, as a chest CT holds them (the label maps hold the heart
// only): vertebral bodies (radius 16 mm, 25 mm high with 5 mm discs between, right of and behind
// the descending aorta, touching it) and the sternum (a plate 10 mm thick and 30 mm wide, 10 mm
// in front of the heart, as long as the heart), each a 1.5 mm cortex at kCortexHu around
// cancellous bone at kCancellousHu (150-250 HU in adults: nearly blood's level); the liver
// (kLiverHu, arterial phase) under the heart's right half.
constexpr double kCortexHu = 1000, kCancellousHu = 220, kLiverHu = 90, kDiscHu = 80, kCortexMm = 1.5;

std::pair<double, double> z_extent(const LabelMap& m, const std::vector<int16_t>& labels);

BeforeBlur chest_bones_and_liver(const LabelMap& truth) {
  const auto [lo, hi] = z_extent(truth, {kAO});
  Vec3 desc{};
  double n = 0;
  for_each_point_of(truth, {kAO}, [&](const Vec3& p) {
    if (p.z < lo + (hi - lo) / 3) desc += p, n += 1;
  });
  desc = desc / n;
  const Vec3 heart = centroid_of(truth, kRV) * 0.5 + centroid_of(truth, kLV) * 0.5;
  double front = 1e300, bottom = 1e300, top = -1e300;
  for_each_point_of(truth, {kLV, kRV, kLA, kRA}, [&](const Vec3& p) {
    front = std::min(front, p.y), bottom = std::min(bottom, p.z), top = std::max(top, p.z);
  });
  const Vec3 spine{desc.x - 22, desc.y + 12, 0};
  constexpr double kSpineMm = 16, kBodyMm = 25, kDiscMm = 5, kSternumHalfWidthMm = 15, kSternumMm = 10;
  const double sternum_back = front - 10, sternum_front = sternum_back - kSternumMm;
  const LabelMap* t = &truth;
  return [=](Volume& ct) {
    const Grid& g = ct.grid;
    for (int64_t k = 0; k < g.size[2]; ++k)
      for (int64_t j = 0; j < g.size[1]; ++j)
        for (int64_t i = 0; i < g.size[0]; ++i) {
          if (t->at(i, j, k) != 0) continue;
          const Vec3 p = g.to_physical({double(i), double(j), double(k)});
          float& v = ct.at(i, j, k);
          // A bone's depth inside its outer surface: cortex within kCortexMm of it.
          const double in_body = std::fmod(p.z - bottom + 1000 * (kBodyMm + kDiscMm), kBodyMm + kDiscMm);
          const double spine_depth =
              std::min(kSpineMm - std::hypot(p.x - spine.x, p.y - spine.y), std::min(in_body, kBodyMm - in_body));
          const double sternum_depth = std::min({kSternumHalfWidthMm - std::abs(p.x - heart.x), p.y - sternum_front,
                                                 sternum_back - p.y, p.z - bottom, top - p.z});
          if (std::hypot(p.x - spine.x, p.y - spine.y) <= kSpineMm && in_body >= kBodyMm)
            v = static_cast<float>(kDiscHu);
          else if (spine_depth >= 0)
            v = static_cast<float>(spine_depth < kCortexMm ? kCortexHu : kCancellousHu);
          else if (sternum_depth >= 0)
            v = static_cast<float>(sternum_depth < kCortexMm ? kCortexHu : kCancellousHu);
          else if (p.z < bottom + 10 && p.x < heart.x)
            v = static_cast<float>(kLiverHu);
        }
  };
}

// A persistent left superior vena cava (0.3-0.5 % of people, 10 % with congenital heart disease):
// a vein of kLeftSvcRadiusMm from the top of the scan down the left of the heart, lateral to the
// LA, behind it along the posterior atrioventricular groove as the coronary sinus (through the
// myocardium where the groove's line crosses it) and into the RA, as bright as the blood
// (contrast injected into the left arm reaches it first). Its voxels are in no compartment.
constexpr double kLeftSvcRadiusMm = 5;

BeforeBlur left_svc(const LabelMap& truth) {
  const Vec3 la = centroid_of(truth, kLA), lv = centroid_of(truth, kLV), ra = centroid_of(truth, kRA);
  double left_edge = -1e300, back = -1e300;
  for_each_point_of(truth, {kLA}, [&](const Vec3& p) { left_edge = std::max(left_edge, p.x); });
  for_each_point_of(truth, {kLA, kLV}, [&](const Vec3& p) {
    if (std::abs(p.z - 0.5 * (la.z + lv.z)) < 5) back = std::max(back, p.y);
  });
  double top = -1e300;
  const Grid& g = truth.grid;
  for (int c = 0; c < 8; ++c)
    top = std::max(top, g.to_physical({(c & 1) ? double(g.size[0] - 1) : 0.0, (c & 2) ? double(g.size[1] - 1) : 0.0,
                                       (c & 4) ? double(g.size[2] - 1) : 0.0})
                            .z);
  // Down the left, then behind the heart at the LA-LV junction's height, into the RA's back wall.
  const double groove_z = 0.5 * (la.z + lv.z);
  const Vec3 behind{0.5 * (la.x + ra.x), back + kLeftSvcRadiusMm, groove_z};
  Vec3 entry = ra;
  double best = 1e300;
  for_each_point_of(truth, {kRA}, [&](const Vec3& p) {
    if (norm(p - behind) < best) best = norm(p - behind), entry = p;
  });
  const std::array<Vec3, 5> path{Vec3{left_edge + kLeftSvcRadiusMm, la.y, top + 10},
                                 Vec3{left_edge + kLeftSvcRadiusMm, la.y, groove_z},
                                 Vec3{la.x, back + kLeftSvcRadiusMm, groove_z}, behind, entry};
  const LabelMap* t = &truth;
  return [path, t](Volume& ct) {
    const Grid& cg = ct.grid;
    for (int64_t k = 0; k < cg.size[2]; ++k)
      for (int64_t j = 0; j < cg.size[1]; ++j)
        for (int64_t i = 0; i < cg.size[0]; ++i) {
          const int16_t l = t->at(i, j, k);
          if (l != 0 && l != kMyocardium) continue;
          const Vec3 p = cg.to_physical({double(i), double(j), double(k)});
          if (distance_to_path(p, path) <= kLeftSvcRadiusMm) ct.at(i, j, k) = static_cast<float>(kBloodHu);
        }
  };
}

double uniform_blood(int16_t, const Vec3&) { return kBloodHu; }

// ---- grids ----

/// The slice range [k0, k1) whose centres lie between z_lo and z_hi (patient z, superior).
std::array<int64_t, 6> z_range(const Grid& g, double z_lo, double z_hi) {
  int64_t k0 = g.size[2], k1 = 0;
  for (int64_t k = 0; k < g.size[2]; ++k) {
    const double z = g.to_physical({0, 0, double(k)}).z;
    if (z >= z_lo && z <= z_hi) k0 = std::min(k0, k), k1 = std::max(k1, k + 1);
  }
  if (k1 <= k0) throw InvalidParameter("variant: the field of view would hold no slice");
  return {0, g.size[0], 0, g.size[1], k0, k1};
}

/// Extent (patient z) of the voxels holding one of `labels`.
std::pair<double, double> z_extent(const LabelMap& m, const std::vector<int16_t>& labels) {
  double lo = 1e300, hi = -1e300;
  for_each_point_of(m, labels, [&](const Vec3& p) { lo = std::min(lo, p.z), hi = std::max(hi, p.z); });
  return {lo, hi};
}

/// The mean of every n voxels along `axis`: thicker slices (a scanner's voxel integrates).
Volume average_along(const Volume& v, int axis, int n) {
  Grid g = v.grid;
  const size_t a = static_cast<size_t>(axis);
  g.size[a] = v.grid.size[a] / n;
  std::array<double, 3> shift{0, 0, 0};
  shift[a] = 0.5 * (n - 1);
  g.origin = v.grid.to_physical({shift[0], shift[1], shift[2]});
  if (a == 0) g.spacing.x *= n;
  if (a == 1) g.spacing.y *= n;
  if (a == 2) g.spacing.z *= n;
  Volume out(g);
  for (int64_t k = 0; k < g.size[2]; ++k)
    for (int64_t j = 0; j < g.size[1]; ++j)
      for (int64_t i = 0; i < g.size[0]; ++i) {
        double s = 0;
        for (int q = 0; q < n; ++q) {
          std::array<int64_t, 3> o{i, j, k};
          o[a] = o[a] * n + q;
          s += v.at(o[0], o[1], o[2]);
        }
        out.at(i, j, k) = static_cast<float>(s / n);
      }
  return out;
}

/// The same voxels in another axis order: new axis a is old axis perm[a], reversed where flip[a].
template <class T>
Image<T> permute(const Image<T>& m, const std::array<int, 3>& perm, const std::array<bool, 3>& flip) {
  Grid g = m.grid;
  const std::array<double, 3> sp{m.grid.spacing.x, m.grid.spacing.y, m.grid.spacing.z};
  std::array<double, 3> nsp{};
  std::array<int64_t, 3> o0{};
  for (size_t a = 0; a < 3; ++a) {
    const size_t p = static_cast<size_t>(perm[a]);
    g.size[a] = m.grid.size[p];
    nsp[a] = sp[p];
    for (int r = 0; r < 3; ++r)
      g.direction(r, static_cast<int>(a)) = m.grid.direction(r, static_cast<int>(p)) * (flip[a] ? -1.0 : 1.0);
    o0[p] = flip[a] ? m.grid.size[p] - 1 : 0;
  }
  g.spacing = {nsp[0], nsp[1], nsp[2]};
  g.origin = m.grid.to_physical({double(o0[0]), double(o0[1]), double(o0[2])});
  Image<T> out(g);
  for (int64_t k = 0; k < g.size[2]; ++k)
    for (int64_t j = 0; j < g.size[1]; ++j)
      for (int64_t i = 0; i < g.size[0]; ++i) {
        const std::array<int64_t, 3> n{i, j, k};
        std::array<int64_t, 3> o{};
        for (size_t a = 0; a < 3; ++a) {
          const size_t p = static_cast<size_t>(perm[a]);
          o[p] = flip[a] ? m.grid.size[p] - 1 - n[a] : n[a];
        }
        out.at(i, j, k) = m.at(o[0], o[1], o[2]);
      }
  return out;
}

Mat3 rotation(const Vec3& axis, double degrees) {
  const double t = degrees * std::numbers::pi / 180, c = std::cos(t), s = std::sin(t);
  const Vec3 u = axis / norm(axis);
  Mat3 r{};
  const double uu[3] = {u.x, u.y, u.z};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      double v = (1 - c) * uu[i] * uu[j] + (i == j ? c : 0);
      if (i != j) {
        const int k = 3 - i - j;
        const double sign = ((i + 1) % 3 == j) ? -1 : 1;
        v += sign * s * uu[k];
      }
      r(i, j) = v;
    }
  return r;
}

/// A grid of the same spacing whose axes are turned by `r` (in patient space), covering v's box.
Grid turned_grid(const Grid& g, const Mat3& r) {
  Grid t = g;
  t.direction = r * g.direction;
  t.origin = {0, 0, 0};
  Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  for (int c = 0; c < 8; ++c) {
    const Vec3 corner = g.to_physical({(c & 1) ? double(g.size[0] - 1) : 0.0, (c & 2) ? double(g.size[1] - 1) : 0.0,
                                       (c & 4) ? double(g.size[2] - 1) : 0.0});
    const Vec3 q = t.to_index(corner);
    lo = {std::min(lo.x, q.x), std::min(lo.y, q.y), std::min(lo.z, q.z)};
    hi = {std::max(hi.x, q.x), std::max(hi.y, q.y), std::max(hi.z, q.z)};
  }
  t.size = {static_cast<int64_t>(std::ceil(hi.x - lo.x)) + 1, static_cast<int64_t>(std::ceil(hi.y - lo.y)) + 1,
            static_cast<int64_t>(std::ceil(hi.z - lo.z)) + 1};
  t.origin = t.to_physical(lo);
  return t;
}

/// The grid widened by `pad` voxels on each side in i and j, `value` there and outside the
/// circle inscribed in the original i-j extent of every slice (a reconstruction circle).
Volume pad_with_circle(const Volume& v, int64_t pad, float value) {
  Grid g = v.grid;
  g.size[0] += 2 * pad, g.size[1] += 2 * pad;
  g.origin = v.grid.to_physical({double(-pad), double(-pad), 0});
  Volume out(g);
  const double cx = 0.5 * double(v.grid.size[0] - 1), cy = 0.5 * double(v.grid.size[1] - 1);
  const double rx = 0.5 * double(v.grid.size[0]), ry = 0.5 * double(v.grid.size[1]);
  for (int64_t k = 0; k < g.size[2]; ++k)
    for (int64_t j = 0; j < g.size[1]; ++j)
      for (int64_t i = 0; i < g.size[0]; ++i) {
        const int64_t si = i - pad, sj = j - pad;
        const double dx = (double(si) - cx) / rx, dy = (double(sj) - cy) / ry;
        const bool inside = si >= 0 && sj >= 0 && si < v.grid.size[0] && sj < v.grid.size[1] && dx * dx + dy * dy <= 1;
        out.at(i, j, k) = inside ? v.at(si, sj, k) : value;
      }
  return out;
}

/// Dilation of a mask by a box of radius r[a] voxels along each axis (three 1-D passes).
std::vector<char> dilate(const Grid& g, std::vector<char> m, const std::array<int64_t, 3>& r) {
  const std::array<int64_t, 3> stride{1, g.size[0], g.size[0] * g.size[1]};
  for (size_t a = 0; a < 3; ++a) {
    std::vector<char> next(m.size(), 0);
    for (int64_t k = 0; k < g.size[2]; ++k)
      for (int64_t j = 0; j < g.size[1]; ++j)
        for (int64_t i = 0; i < g.size[0]; ++i) {
          const int64_t v = g.index(i, j, k);
          if (!m[static_cast<size_t>(v)]) continue;
          const int64_t pos = a == 0 ? i : (a == 1 ? j : k);
          for (int64_t d = std::max<int64_t>(-r[a], -pos); d <= r[a] && pos + d < g.size[a]; ++d)
            next[static_cast<size_t>(v + d * stride[a])] = 1;
        }
    m.swap(next);
  }
  return m;
}

std::array<int64_t, 3> radius_voxels(const Grid& g, double mm) {
  return {static_cast<int64_t>(std::ceil(mm / g.spacing.x)), static_cast<int64_t>(std::ceil(mm / g.spacing.y)),
          static_cast<int64_t>(std::ceil(mm / g.spacing.z))};
}

/// Zeroes the mask's voxels outside the CT's field of view.
void clip_to(LabelMap& m, const Grid& ct) {
  for (int64_t k = 0; k < m.grid.size[2]; ++k)
    for (int64_t j = 0; j < m.grid.size[1]; ++j)
      for (int64_t i = 0; i < m.grid.size[0]; ++i)
        if (!ct.contains(ct.nearest_voxel(m.grid.to_physical({double(i), double(j), double(k)})))) m.at(i, j, k) = 0;
}

// ---- the variants ----

// ---- DICOM series ----

/// Slices of `ct` (trilinear, clamped to its edge) in the plane of `row` and `col` through each
/// of `positions`, with ct's pixel spacing, nx by ny pixels.
Scan::DicomSeries slices_of(const Volume& ct, const Vec3& row, const Vec3& col, int64_t nx, int64_t ny,
                            std::vector<Vec3> positions) {
  Grid g = ct.grid;
  g.size = {nx, ny, static_cast<int64_t>(positions.size())};
  g.spacing = {ct.grid.spacing.x, ct.grid.spacing.y, 1};
  const Vec3 n = cross(row, col);
  for (int r = 0; r < 3; ++r) g.direction(r, 0) = row[r], g.direction(r, 1) = col[r], g.direction(r, 2) = n[r];
  Scan::DicomSeries s{Volume(g), std::move(positions)};
  const Field at = grid_field(ct);
  for (int64_t k = 0; k < g.size[2]; ++k)
    for (int64_t j = 0; j < ny; ++j)
      for (int64_t i = 0; i < nx; ++i)
        s.slices.at(i, j, k) = static_cast<float>(at.f(
            s.positions[static_cast<size_t>(k)] + row * (double(i) * g.spacing.x) + col * (double(j) * g.spacing.y)));
  return s;
}

Scan label_map_variant(const VariantDef& v, LabelMap truth) {
  const std::string& n = v.name;
  const auto suffix = [&](const std::string& s) { return n.size() >= s.size() && n.substr(n.size() - s.size()) == s; };
  BloodHu blood = uniform_blood;
  if (suffix("separate-pools")) {
    // The septa resolved: the left pool's voxels within 1.2 mm of the right pool become wall.
    std::vector<char> right(truth.data.size(), 0);
    for (size_t x = 0; x < truth.data.size(); ++x) right[x] = is_compartment(truth.data[x]) && !is_left(truth.data[x]);
    const std::vector<char> near = dilate(truth.grid, right, radius_voxels(truth.grid, 1.2));
    for (size_t x = 0; x < truth.data.size(); ++x)
      if (near[x] && is_compartment(truth.data[x]) && is_left(truth.data[x])) truth.data[x] = kMyocardium;
  } else if (suffix("cardiac-fov")) {
    const double top = z_extent(truth, {kLA, kRA}).second + 15;
    truth = crop(truth, z_range(truth.grid, -1e300, top));
  } else if (suffix("apex-cut")) {
    const double bottom = z_extent(truth, {kLV}).first + 20;
    truth = crop(truth, z_range(truth.grid, bottom, 1e300));
  } else if (suffix("left-only")) {
    blood = [](int16_t l, const Vec3&) { return is_left(l) ? kBloodHu : kUnenhancedHu; };
  } else if (suffix("right-phase")) {
    blood = [](int16_t l, const Vec3&) { return is_left(l) ? kUnenhancedHu : kBloodHu; };
  } else if (suffix("saline-chaser")) {
    blood = [](int16_t l, const Vec3&) { return is_left(l) ? kBloodHu : 0.5 * kBloodHu; };
  } else if (suffix("z-gradient")) {
    const auto [lo, hi] = z_extent(truth, {kLV, kRV, kLA, kRA, kAO, kPA});
    blood = [lo = lo, hi = hi](int16_t, const Vec3& p) {
      return 280 + 200 * std::clamp((p.z - lo) / (hi - lo), 0.0, 1.0);
    };
  } else if (suffix("dilated") || suffix("small-heart")) {
    const double s = suffix("dilated") ? 1.3 : 0.5;
    truth.grid.spacing = truth.grid.spacing * s;
    truth.grid.origin = truth.grid.origin * s;
  } else if (suffix("no-aorta")) {
    for (auto& l : truth.data)
      if (l == kAO) l = 0;
  }
  Scan scan;
  BeforeBlur extra;
  if (suffix("pacing-lead")) extra = pacing_lead(truth);
  if (suffix("valve-prosthesis")) extra = aortic_valve_prosthesis(truth);
  if (suffix("chest-bone")) extra = chest_bones_and_liver(truth);
  if (suffix("left-svc")) extra = left_svc(truth);
  scan.ct = synthesise(truth, blood, extra);
  if (suffix("left-only") || suffix("right-phase"))
    for (auto& l : truth.data)
      if (std::find(v.absent.begin(), v.absent.end(), l) != v.absent.end()) l = 0;
  // Thick slices of 2.5 mm, voxels of 1.46 mm along x: the mean of as many voxels as make them.
  const auto voxels_for = [](double mm, double spacing) {
    return std::max(1, static_cast<int>(std::lround(mm / spacing)));
  };
  if (suffix("thick-slices")) scan.ct = average_along(scan.ct, 2, voxels_for(2.5, scan.ct.grid.spacing.z));
  if (suffix("anisotropic")) scan.ct = average_along(scan.ct, 0, voxels_for(1.46, scan.ct.grid.spacing.x));
  if (suffix("flipped")) scan.ct = permute(scan.ct, {2, 0, 1}, {true, false, false});
  if (suffix("oblique"))
    scan.ct = resample_onto(scan.ct, turned_grid(scan.ct.grid, rotation({1, 0, 0}, 20) * rotation({0, 0, 1}, 15)),
                            static_cast<float>(kSoftHu));
  if (suffix("padded")) scan.ct = pad_with_circle(scan.ct, scan.ct.grid.size[0] / 5, static_cast<float>(kPadding));
  for (const char* kind : {"dicom-tilt", "dicom-uneven", "dicom-missing-slice"})
    if (suffix(kind)) {
      scan.dicom = dicom_series(scan.ct, kind);
      scan.ct = Volume();
    }
  scan.truth = std::move(truth);
  return scan;
}

Scan real_ct_variant(const VariantDef& v, const fs::path& data, bool small) {
  const fs::path d = data / "cta-chest";
  Scan scan;
  scan.ct = read_volume(d / "ct.nii.gz");
  scan.ref_ct = scan.ct;
  scan.ref_aorta = read_label_map(d / "ref_aorta.nii.gz");
  scan.ref_pa = read_label_map(d / "ref_pulmonary_artery.nii.gz");
  scan.ref_heart = read_label_map(d / "ref_heart.nii.gz");
  (void)small;  // the real CT is small already (120 x 126 x 164)
  const std::string& n = v.name;
  if (n == "R-flipped") {
    scan.ct = permute(scan.ct, {1, 2, 0}, {false, true, true});
  } else if (n == "R-padded") {
    scan.ct = pad_with_circle(scan.ct, scan.ct.grid.size[0] / 5, -3024.0f);
  } else if (n == "R-thick-slices") {
    scan.ct = average_along(scan.ct, 2, 2);
  } else if (n == "R-cardiac-fov") {
    const double top = z_extent(*scan.ref_heart, {1}).second + 15;
    scan.ct = crop(scan.ct, z_range(scan.ct.grid, -1e300, top));
  } else if (n == "R-venous-phase") {
    // Half the enhancement in the heart and great vessels (bone keeps its HU): blood 200-300 HU,
    // darker than the cortex of the ribs and spine.
    std::vector<char> vessel(scan.ct.data.size(), 0);
    const Grid& g = scan.ct.grid;
    for (int64_t k = 0; k < g.size[2]; ++k)
      for (int64_t j = 0; j < g.size[1]; ++j)
        for (int64_t i = 0; i < g.size[0]; ++i) {
          const Vec3 p = g.to_physical({double(i), double(j), double(k)});
          vessel[static_cast<size_t>(g.index(i, j, k))] = scan.ref_heart->at_point_or(p, int16_t{0}) ||
                                                          scan.ref_aorta->at_point_or(p, int16_t{0}) ||
                                                          scan.ref_pa->at_point_or(p, int16_t{0});
        }
    vessel = dilate(g, vessel, radius_voxels(g, 3.0));
    for (size_t x = 0; x < vessel.size(); ++x)
      if (vessel[x] && scan.ct.data[x] > kSoftHu)
        scan.ct.data[x] = static_cast<float>(kSoftHu + 0.5 * (scan.ct.data[x] - kSoftHu));
  }
  for (LabelMap* m : {&*scan.ref_aorta, &*scan.ref_pa, &*scan.ref_heart}) clip_to(*m, scan.ct.grid);
  return scan;
}

constexpr double kTiltDeg = 20;  // a gantry tilt as used to spare the eyes in head CT: up to 30

}  // namespace

Scan::DicomSeries dicom_series(const Volume& ct, const std::string& kind) {
  const Grid& g = ct.grid;
  const Vec3 x = g.direction.column(0), y = g.direction.column(1), z = g.direction.column(2);
  const double dz = g.spacing.z;
  std::vector<Vec3> pos;
  if (kind == "dicom-tilt") {
    const double t = kTiltDeg * std::numbers::pi / 180;
    const Vec3 col = y * std::cos(t) + z * std::sin(t);
    const auto ny = static_cast<int64_t>(std::ceil(static_cast<double>(g.size[1]) / std::cos(t)));
    // Table positions from where the plane's far edge reaches the CT's first slice to its last.
    const double rise = static_cast<double>(ny - 1) * g.spacing.y * std::sin(t);
    const auto before = static_cast<int64_t>(std::ceil(rise / dz));
    for (int64_t k = -before; k < g.size[2]; ++k) pos.push_back(g.origin + z * (static_cast<double>(k) * dz));
    return slices_of(ct, x, col, g.size[0], ny, std::move(pos));
  }
  if (kind == "dicom-uneven") {
    const double gaps[3] = {0.9, 1.0, 1.1};
    for (double d = 0; d <= static_cast<double>(g.size[2] - 1) * dz; d += gaps[pos.size() % 3] * dz)
      pos.push_back(g.origin + z * d);
    return slices_of(ct, x, y, g.size[0], g.size[1], std::move(pos));
  }
  if (kind != "dicom-missing-slice") throw InvalidParameter("unknown DICOM series kind '" + kind + "'");
  for (int64_t k = 0; k < g.size[2]; ++k)
    if (k != g.size[2] / 2) pos.push_back(g.origin + z * (static_cast<double>(k) * dz));
  return slices_of(ct, x, y, g.size[0], g.size[1], std::move(pos));
}

const std::vector<VariantDef>& all() {
  static const std::vector<VariantDef> v = {
      {"A-base", "resolution", "the MM-WHS template as the project's MM-WHS CT (0.49 x 0.49 x 0.625 mm)", {}},
      {"B-base", "resolution", "MM-WHS training case 1012, another patient (0.49 x 0.49 x 0.625 mm)", {}},
      {"C-fine", "resolution", "MM-WHS test case 1 at 0.355 x 0.355 x 0.45 mm", {}},
      {"A-separate-pools", "resolution", "septa resolved: the left pool 1.2 mm away from the right everywhere", {}},
      {"A-thick-slices", "resolution", "2.5 mm slices (the mean of as many)", {}, 0.85},
      {"A-anisotropic", "resolution", "voxels 1.46 mm along x (the mean of as many)", {}},
      {"A-cardiac-fov", "field of view", "the scan ends 15 mm above the atria (no arch)", {}},
      {"A-apex-cut", "field of view", "the scan starts 20 mm above the LV's lowest point", {}},
      {"A-left-only", "contrast", "left heart enhanced only: RV, RA, PA at 150 HU", {kRV, kRA, kPA}},
      {"A-right-phase", "contrast", "right heart and PA enhanced only: LV, LA, AO at 150 HU", {kLV, kLA, kAO}},
      {"A-saline-chaser", "contrast", "right heart and PA half as bright as the left (190 HU)", {}},
      {"A-z-gradient", "contrast", "enhancement from 480 HU at the top to 280 HU at the bottom", {}},
      {"A-dilated", "anatomy", "the whole anatomy 1.3 times larger (2.2 times the volume)", {}},
      {"A-small-heart", "anatomy", "the whole anatomy half the size (an eighth of the volume)", {}, 0.85},
      {"A-no-aorta", "anatomy", "no aorta (its voxels soft tissue)", {kAO}},
      {"A-pacing-lead",
       "anatomy",
       "a pacing lead (2500 HU, 2 mm) from the SVC through RA and RV to the apex, metal streaks",
       {}},
      {"A-valve-prosthesis",
       "anatomy",
       "a prosthetic aortic valve: a 2500 HU ring (4 mm high, 1.5 mm thick) at the annulus, metal streaks",
       {}},
      {"A-left-svc",
       "anatomy",
       "a persistent left superior vena cava (10 mm, bright) down the heart's left and behind it into the RA",
       {}},
      {"A-chest-bone",
       "chest CT",
       "vertebrae and sternum (1.5 mm cortex at 1000 HU, cancellous bone at 220 HU) and liver (90 HU) beside the heart",
       {}},
      {"A-flipped", "orientation", "voxel axes permuted (k, i, j) and the first reversed", {}},
      {"A-oblique", "orientation", "resampled onto axes turned 20 degrees about x and 15 about z", {}},
      {"A-padded", "orientation", "-2048 outside the reconstruction circle, the grid 40 % wider", {}},
      {"A-dicom-tilt", "orientation", "a DICOM series with a gantry tilt of 20 degrees", {}},
      {"A-dicom-uneven", "orientation", "a DICOM series with slices 0.9, 1.0 and 1.1 spacings apart in turn", {}},
      {"A-dicom-missing-slice",
       "orientation",
       "a DICOM series without its middle slice (refused)",
       {},
       0.90,
       "misses slices"},
      {"R-base", "chest CT", "the real CT angiogram as it is", {}, 0.85},
      {"R-flipped", "orientation", "the real CT with its voxel axes permuted (j, k, i), two reversed", {}, 0.85},
      {"R-padded", "orientation", "the real CT with -3024 outside the reconstruction circle", {}, 0.85},
      {"R-thick-slices", "resolution", "the real CT with 3 mm slices (the mean of two)", {}, 0.85},
      {"R-cardiac-fov", "field of view", "the real CT ending 15 mm above the heart (no arch)", {}, 0.85},
      {"R-venous-phase",
       "chest CT",
       "the real CT with half the enhancement in the heart and vessels (bone brighter)",
       {},
       0.85},
  };
  return v;
}

const VariantDef& find(const std::string& name) {
  for (const auto& v : all())
    if (v.name == name) return v;
  throw InvalidParameter("unknown variant '" + name + "'");
}

bool source_present(const VariantDef& v, const fs::path& data) { return fs::exists(source_file(v.name[0], data)); }

Scan make(const VariantDef& v, const fs::path& data, bool small) {
  const fs::path src = source_file(v.name[0], data);
  if (!fs::exists(src)) throw IoError("variant " + v.name + ": " + src.string() + " is absent");
  if (v.name[0] == 'R') return real_ct_variant(v, data, small);
  LabelMap raw = read_label_map(src);
  if (small) raw = every_second(raw);
  return label_map_variant(v, v.name[0] == 'A' ? from_template_numbering(raw) : from_mmwhs_numbering(raw));
}

}  // namespace heartmesh::variants
