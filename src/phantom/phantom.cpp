// The synthetic cardiac CT phantom. Geometry is documented in phantom.h; numbers are mm, LPS.
#include "heartmesh/phantom.h"

#include <cmath>

#include "heartmesh/error.h"
#include "heartmesh/parallel.h"
#include "phantom/noise.h"
#include "phantom/shapes.h"

namespace heartmesh {
namespace {

using phantom::Shape;

/// A valve opening: a short cylinder through the walls between two compartments. Its blood
/// belongs to the downstream-of-ventricle side (atrium or great vessel), so the ventricles stay
/// pure primitives with closed-form volumes.
struct Valve {
  Shape cyl;
  int16_t label;
};

/// Shapes with a shared bounding box, so a point far from all of them is rejected at once.
struct Group {
  phantom::Box box;
  std::vector<Shape> shapes;
  void add(const Shape& s) {
    shapes.push_back(s);
    box.add(s.box.lo, 0);
    box.add(s.box.hi, 0);
  }
  bool inside(const Vec3& x, double t = 0) const {
    if (!box.contains(x, t)) return false;
    for (const auto& s : shapes)
      if (s.inside(x, t)) return true;
    return false;
  }
};

/// The phantom's anatomy, built once.
struct Anatomy {
  std::vector<std::vector<Shape>> blood;  // index = label 1..6 (entry 0 empty)
  Shape lv_outer;                         // LV plus its wall: carved out of the RV
  std::vector<Valve> valves;
  std::vector<Group> bone;
  std::vector<Shape> vessels, bridge, lungs;
  phantom::Box heart_box;

  Anatomy() {
    blood.resize(7);
    const Vec3 lv_c{20, 5, -20}, lv_semi = phantom_lv_semi_axes();
    blood[kLV] = {phantom::ellipsoid(lv_c, lv_semi)};
    lv_outer = phantom::ellipsoid(lv_c, lv_semi + Vec3{10, 10, 10});
    blood[kRV] = {phantom::ellipsoid({-12, -22, -15}, {32, 24, 34})};
    blood[kLA] = {phantom::ellipsoid({21.4, 20.8, 31}, {20, 15, 15})};
    blood[kRA] = {phantom::ellipsoid({-26.9, 4.9, 26.2}, {18, 18, 20})};
    // Aorta: ascending from the root, an arch over the LA, descending beside the spine.
    const Vec3 asc{2, -5, 0}, desc{28, 62, 0};
    const double arch_z = 40;
    const Vec3 arch_c = (asc + desc) * 0.5 + Vec3{0, 0, arch_z};
    const double arch_r = 0.5 * norm(desc - asc);
    blood[kAO] = {phantom::cylinder({asc.x, asc.y, 17}, {asc.x, asc.y, arch_z}, 13),
                  phantom::torus_arc(arch_c, asc - desc, arch_r, 12),
                  phantom::cylinder({desc.x, desc.y, arch_z}, {desc.x, desc.y, -110}, 11)};
    // Pulmonary trunk with its bifurcation into left and right pulmonary arteries.
    const Vec3 bif{20, -25, 50};
    blood[kPA] = {phantom::cylinder({6, -34, 21}, bif, 11), phantom::tube(bif, {47, -8, 58}, 8, 6),
                  phantom::tube(bif, {-18, -42, 72}, 8, 6)};
    valves = {{phantom::cylinder({20, 10, 5}, {22, 24, 35}, 10), kLA},     // mitral
              {phantom::cylinder({12, -2, 0}, {2, -5, 30}, 10), kAO},      // aortic
              {phantom::cylinder({-18, -20, -5}, {-26, 2, 22}, 12), kRA},  // tricuspid
              {phantom::cylinder({-5, -30, 0}, {8, -35, 27}, 9), kPA}};    // pulmonary
    // Bone: spine (vertebral bodies with discs), sternum, ribs (elliptic arcs, tubes of r 5 mm).
    bone.emplace_back();
    for (double z = -92; z < 92; z += 26) bone.back().add(phantom::cylinder({10, 92, z}, {10, 92, z + 22}, 17));
    // Sternum: 1.5 mm of soft tissue between it and the RV wall (nearly touching, as in patients).
    bone.back().add(phantom::cylinder({-8, -59.5, -80}, {-8, -59.5, 60}, 8));
    for (double z : {-70.0, -40.0, -10.0, 20.0, 50.0, 80.0})
      for (double side : {-1.0, 1.0}) {
        bone.emplace_back();
        for (int s = 0; s < 14; ++s) {
          const double t0 = M_PI * s / 14.0, t1 = M_PI * (s + 1) / 14.0;
          const auto at = [&](double t) {
            return Vec3{side * 100 * std::sin(t), 20 - 88 * std::cos(t), z + 6 * std::sin(t)};
          };
          if (s < 2) continue;  // ribs end short of the sternum (costal cartilage is soft tissue)
          bone.back().add(phantom::tube(at(t0), at(t1), 5, 5));
        }
      }
    // Thin vessels: coronary arteries from the aortic root, thin tapering veins into the LA.
    // Valve openings are short tunnels (the chambers nearly abut at each valve, as in patients).
    vessels = {phantom::tube({-8, -10, 28}, {-28, -32, 12}, 1.8, 1.5),
               phantom::tube({-28, -32, 12}, {-36, -30, -25}, 1.5, 1.0),
               phantom::tube({12, -12, 28}, {38, -18, 8}, 1.8, 1.5),
               phantom::tube({38, -18, 8}, {50, -2, -30}, 1.5, 1.0)};
    for (const Vec3& end : {Vec3{58, 40, 48}, Vec3{56, 36, 26}, Vec3{-10, 44, 50}, Vec3{-8, 40, 28}})
      vessels.push_back(phantom::tube({22, 25, 40}, end, 1.8, 1.2));
    bridge = {phantom::tube({8, 22, 38}, {-14, 12, 32}, 1.6, 1.6)};
    lungs = {phantom::ellipsoid({-72, 25, 0}, {42, 62, 95}), phantom::ellipsoid({72, 25, 0}, {42, 62, 95})};
    for (const auto& group : blood)
      for (const auto& s : group) {
        heart_box.add(s.box.lo, 12);
        heart_box.add(s.box.hi, 12);
      }
  }

  /// Inside a bone more than 2 mm from its surface: cancellous bone (cortex is the outer 2 mm).
  bool cancellous(const Vec3& x) const {
    for (const auto& gr : bone)
      if (gr.inside(x, -2.0)) return true;
    return false;
  }

  int16_t label_at(const PhantomParams& p, const Vec3& x) const {
    if (heart_box.contains(x, 0)) {
      for (int l = kLV; l <= kPA; ++l)
        for (const auto& s : blood[static_cast<size_t>(l)])
          if (s.inside(x) && !(l == kRV && lv_outer.inside(x))) return static_cast<int16_t>(l);
      for (const auto& v : valves)
        if (v.cyl.inside(x)) return v.label;
    }
    for (const auto& gr : bone)
      if (gr.inside(x)) return kBone;
    for (const auto& s : vessels)
      if (s.inside(x)) return kVessel;
    for (const auto& s : bridge)
      if (s.inside(x)) return kBridge;
    if (heart_box.contains(x, 0)) {
      for (int l = kLV; l <= kPA; ++l)
        for (const auto& s : blood[static_cast<size_t>(l)])
          if (s.inside(x, p.wall_mm[static_cast<size_t>(l)])) return kMyocardium;
      for (const auto& v : valves)
        if (v.cyl.inside(x, 2.0)) return kMyocardium;
    }
    for (const auto& s : lungs)
      if (s.inside(x)) return kLung;
    const double ex = x.x / 140.0, ey = (x.y - 20) / 112.0;
    return ex * ex + ey * ey <= 1.0 ? int16_t(kBackground) : int16_t(-1);  // -1: air outside the body
  }
};

const Anatomy& anatomy() {
  static const Anatomy a;
  return a;
}

double hu_of(const PhantomParams& p, int16_t label) {
  switch (label) {
    case kLV:
    case kLA:
    case kAO:
      return p.hu_blood_left;
    case kRV:
    case kRA:
    case kPA:
      return p.hu_blood_right;
    case kVessel:
      return p.hu_blood_left;
    case kBridge:
      return 0.5 * (p.hu_blood_left + p.hu_blood_right);
    case kMyocardium:
      return p.hu_myocardium;
    case kBone:
      return p.hu_bone;
    case kLung:
      return p.hu_lung;
    case kBackground:
      return p.hu_soft;
    default:
      return p.hu_air;
  }
}

}  // namespace

Vec3 phantom_lv_semi_axes() { return {22, 22, 36}; }

std::array<int64_t, 3> phantom_size(const std::string& name) {
  if (name == "tiny") return {64, 64, 52};
  if (name == "small") return {160, 160, 131};
  if (name == "medium") return {256, 256, 184};
  if (name == "seed") return {512, 512, 368};
  throw InvalidParameter("unknown phantom size '" + name + "' (use tiny, small, medium or seed)");
}

Grid phantom_grid(const std::array<int64_t, 3>& size) {
  const Vec3 fov{512 * 0.439, 512 * 0.439, 368 * 0.5};
  const Vec3 centre{0, 20, 0};
  Grid g;
  g.size = size;
  for (int a = 0; a < 3; ++a) {
    if (size[static_cast<size_t>(a)] < 8) throw InvalidParameter("phantom needs at least 8 voxels per axis");
    g.spacing[a] = fov[a] / static_cast<double>(size[static_cast<size_t>(a)]);
    g.origin[a] = centre[a] - 0.5 * fov[a] + 0.5 * g.spacing[a];
  }
  return g;
}

int16_t phantom_label_at(const PhantomParams& p, const Vec3& x) {
  const int16_t l = anatomy().label_at(p, x);
  return l < 0 ? int16_t(kBackground) : l;
}

Phantom make_phantom(const PhantomParams& p) {
  Phantom out;
  const Grid g = phantom_grid(p.size);
  out.labels = LabelMap(g);
  out.ct = Volume(g);
  const auto& A = anatomy();
  parallel_for(g.size[2], 1, [&](long k0, long k1) {
    for (int64_t k = k0; k < k1; ++k)
      for (int64_t j = 0; j < g.size[1]; ++j)
        for (int64_t i = 0; i < g.size[0]; ++i) {
          const Vec3 x = g.to_physical({static_cast<double>(i), static_cast<double>(j), static_cast<double>(k)});
          const int16_t l = A.label_at(p, x);
          const auto idx = static_cast<size_t>(g.index(i, j, k));
          out.labels.data[idx] = l < 0 ? int16_t(kBackground) : l;
          out.ct.data[idx] = static_cast<float>(l == kBone && A.cancellous(x) ? p.hu_bone_cancellous : hu_of(p, l));
        }
  });
  phantom::blur_and_noise(out.ct, p.blur_mm, p.noise_hu, p.seed);
  return out;
}

std::map<int, double> phantom_label_volumes(const PhantomParams& p, double cell_mm, int levels) {
  const Grid g = phantom_grid(p.size);
  const auto& A = anatomy();
  // The heart's box clipped to the field of view, in cells of cell_mm (labels 1-7 lie inside it).
  Vec3 lo = g.to_physical({-0.5, -0.5, -0.5}), hi = g.to_physical({g.size[0] - 0.5, g.size[1] - 0.5, g.size[2] - 0.5});
  for (int a = 0; a < 3; ++a) {
    lo[a] = std::max(lo[a], A.heart_box.lo[a]);
    hi[a] = std::min(hi[a], A.heart_box.hi[a]);
  }
  const int64_t n[3] = {static_cast<int64_t>(std::ceil((hi.x - lo.x) / cell_mm)),
                        static_cast<int64_t>(std::ceil((hi.y - lo.y) / cell_mm)),
                        static_cast<int64_t>(std::ceil((hi.z - lo.z) / cell_mm))};
  const Vec3 h{(hi.x - lo.x) / n[0], (hi.y - lo.y) / n[1], (hi.z - lo.z) / n[2]};
  std::vector<std::map<int, double>> per_slab(static_cast<size_t>(n[2]));
  // Integrates one cell: if its 8 corners and centre agree it is uniform, else split in 8.
  std::function<void(const Vec3&, const Vec3&, int, std::map<int, double>&)> cell =
      [&](const Vec3& c0, const Vec3& d, int level, std::map<int, double>& acc) {
        const Vec3 centre = c0 + d * 0.5;
        const int16_t lc = A.label_at(p, centre);
        bool uniform = true;
        for (int c = 0; c < 8 && uniform; ++c)
          uniform = A.label_at(p, c0 + Vec3{(c & 1) * d.x, ((c >> 1) & 1) * d.y, ((c >> 2) & 1) * d.z}) == lc;
        if (uniform || level == levels) {
          acc[lc < 0 ? 0 : lc] += d.x * d.y * d.z;
          return;
        }
        const Vec3 hd = d * 0.5;
        for (int c = 0; c < 8; ++c)
          cell(c0 + Vec3{(c & 1) * hd.x, ((c >> 1) & 1) * hd.y, ((c >> 2) & 1) * hd.z}, hd, level + 1, acc);
      };
  parallel_for(n[2], 1, [&](long k0, long k1) {
    for (int64_t k = k0; k < k1; ++k)
      for (int64_t j = 0; j < n[1]; ++j)
        for (int64_t i = 0; i < n[0]; ++i)
          cell(lo + Vec3{i * h.x, j * h.y, k * h.z}, h, 0, per_slab[static_cast<size_t>(k)]);
  });
  std::map<int, double> total;
  for (const auto& s : per_slab)
    for (const auto& [l, v] : s) total[l] += v / 1000.0;
  return total;
}

}  // namespace heartmesh
