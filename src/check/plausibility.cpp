#include "heartmesh/plausibility.h"

#include <algorithm>
#include <cstdio>
#include <limits>

namespace heartmesh {

namespace {

/// Volume bounds (mL) for a chamber, from a small child's heart (about a tenth of the adult
/// normal) to twice the adult upper normal (a dilated chamber). Adult end-diastolic volumes by
/// CT are about LV 90-200 mL, RV 100-250, LA 50-130, RA 60-180 (Lin et al., JACC Cardiovasc
/// Imaging 2008; Maffei et al., Eur Radiol 2011). The great vessels' volumes depend on how much
/// of them the scan covers and are not bounded.
struct Range {
  double lo, hi;
};
constexpr std::array<Range, 7> kVolumeMl{{{0, 0}, {3, 500}, {3, 550}, {2, 300}, {2, 400}, {0, 0}, {0, 0}}};

/// Chambers scale together with body size; disease enlarges one, rarely beyond three times the
/// other (RV/LV) or four times (an atrium against its ventricle).
struct Ratio {
  int16_t a, b;
  double lo, hi;
};
constexpr std::array<Ratio, 3> kRatios{{{kRV, kLV, 1.0 / 3, 3.0}, {kLA, kLV, 0.25, 4.0}, {kRA, kRV, 0.25, 4.0}}};

/// The chambers' blood fits in a box no longer than this: the adult heart is about 12 cm long,
/// a dilated one up to about 16 cm.
constexpr double kMaxChamberExtentMm = 200;

/// The border a grid face lies on, named by its outward normal's dominant patient axis (LPS).
std::string border_name(const Grid& g, int axis, bool high) {
  const Vec3 n = g.direction.column(axis) * (high ? 1.0 : -1.0);
  const double ax = std::abs(n.x), ay = std::abs(n.y), az = std::abs(n.z);
  if (ax >= ay && ax >= az) return n.x > 0 ? "left" : "right";
  if (ay >= az) return n.y > 0 ? "posterior" : "anterior";
  return n.z > 0 ? "superior" : "inferior";
}

bool is_chamber(int l) { return l == kLV || l == kRV || l == kLA || l == kRA; }

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f", v);
  return b;
}

}  // namespace

std::string CompartmentStatus::name() const {
  switch (kind) {
    case kFound:
      return "found";
    case kCutByFieldOfView:
      return "cut by the field of view";
    case kNotEnhanced:
      return "not enhanced";
    default:
      return "absent";
  }
}

bool Plausibility::partial() const {
  for (int l = kLV; l <= kPA; ++l) {
    const auto k = status[static_cast<size_t>(l)].kind;
    if (k == CompartmentStatus::kAbsent || k == CompartmentStatus::kNotEnhanced ||
        (is_chamber(l) && k == CompartmentStatus::kCutByFieldOfView))
      return true;
  }
  return false;
}

std::vector<std::string> Plausibility::warnings() const {
  std::vector<std::string> w;
  for (int l = kLV; l <= kPA; ++l) {
    const CompartmentStatus& s = status[static_cast<size_t>(l)];
    const std::string name(label_name(l));
    if (s.kind == CompartmentStatus::kAbsent)
      w.push_back(name +
                  " is absent: not found in the scan (not enhanced, outside the field of view, or not in the "
                  "anatomy)");
    if (s.kind == CompartmentStatus::kCutByFieldOfView && is_chamber(l)) {
      std::string b;
      for (const auto& x : s.borders) {
        if (!b.empty()) b += ", ";
        b += x;
      }
      std::string line = name;
      line += " is cut by the field of view (";
      line += b;
      line += " border): the model holds part of it";
      w.push_back(line);
    }
  }
  // The side not enhanced: one line for its compartments.
  std::string dim;
  for (int l = kLV; l <= kPA; ++l)
    if (status[static_cast<size_t>(l)].kind == CompartmentStatus::kNotEnhanced)
      dim += (dim.empty() ? "" : ", ") + std::string(label_name(l));
  if (!dim.empty()) {
    const bool left = enhanced == EnhancedSides::kLeft;
    w.push_back(dim + " not enhanced: the model holds the " + (left ? "left" : "right") + " heart only; the " +
                (left ? "right" : "left") + " heart's blood" +
                (dim_level_hu ? " (about " + fmt(*dim_level_hu) + " HU)" : std::string()) +
                " is dimmer than the blood-pool isovalue");
  }
  for (const auto& f : implausible) w.push_back(f.message);
  return w;
}

nlohmann::json Plausibility::to_json() const {
  nlohmann::json comps = nlohmann::json::object();
  for (int l = kLV; l <= kPA; ++l) {
    const CompartmentStatus& s = status[static_cast<size_t>(l)];
    comps[std::string(label_name(l))] = {{"status", s.name()}, {"borders", s.borders}, {"volume_ml", s.volume_ml}};
  }
  nlohmann::json found = nlohmann::json::array();
  for (const auto& f : implausible) found.push_back({{"check", f.check}, {"message", f.message}});
  return {{"compartments", comps}, {"enhanced", to_string(enhanced)},  {"partial", partial()},
          {"implausible", found},  {"plausible", implausible.empty()}, {"warnings", warnings()}};
}

Plausibility check_plausibility(const LabelMap& labels, EnhancedSides enhanced, std::optional<double> dim_level_hu) {
  const Grid& g = labels.grid;
  std::array<int64_t, 7> count{};
  std::array<Vec3, 7> sum{};
  std::array<double, 7> top{};  // the highest voxel centre (patient z, superior)
  top.fill(-1e300);
  std::array<std::array<bool, 6>, 7> touches{};
  std::array<std::array<bool, 7>, 7> touch{};                // two compartments share a voxel face
  Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};  // the chambers' box
  for (int64_t k = 0; k < g.size[2]; ++k)
    for (int64_t j = 0; j < g.size[1]; ++j)
      for (int64_t i = 0; i < g.size[0]; ++i) {
        const int16_t l = labels.at(i, j, k);
        if (!is_compartment(l)) continue;
        const size_t li = static_cast<size_t>(l);
        const Vec3 p = g.to_physical({double(i), double(j), double(k)});
        ++count[li];
        sum[li] += p;
        top[li] = std::max(top[li], p.z);
        const std::array<int64_t, 3> v{i, j, k};
        for (size_t a = 0; a < 3; ++a) {
          if (v[a] == 0) touches[li][2 * a] = true;
          if (v[a] == g.size[a] - 1) touches[li][2 * a + 1] = true;
        }
        for (size_t a = 0; a < 3; ++a) {
          std::array<int64_t, 3> u = v;
          if (++u[a] == g.size[a]) continue;
          const int16_t m = labels.at(u[0], u[1], u[2]);
          if (m != l && is_compartment(m)) touch[li][static_cast<size_t>(m)] = touch[static_cast<size_t>(m)][li] = true;
        }
        if (is_chamber(l)) {
          lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
          hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
        }
      }
  Plausibility out;
  out.enhanced = enhanced;
  out.dim_level_hu = dim_level_hu;
  for (int l = kLV; l <= kPA; ++l) {
    const size_t li = static_cast<size_t>(l);
    CompartmentStatus& s = out.status[li];
    const bool enhanced_side = enhanced == EnhancedSides::kBoth || is_left(l) == (enhanced == EnhancedSides::kLeft);
    if (count[li] == 0 && !enhanced_side) s.kind = CompartmentStatus::kNotEnhanced;
    if (count[li] == 0) continue;
    s.volume_ml = double(count[li]) * g.voxel_volume() / 1000.0;
    s.centroid = sum[li] / double(count[li]);
    s.kind = CompartmentStatus::kFound;
    for (int f = 0; f < 6; ++f)
      if (touches[li][static_cast<size_t>(f)]) {
        s.kind = CompartmentStatus::kCutByFieldOfView;
        s.borders.push_back(border_name(g, f / 2, f % 2 == 1));
      }
  }
  const auto found = [&](int16_t l) {
    const auto k = out.status[static_cast<size_t>(l)].kind;
    return k == CompartmentStatus::kFound || k == CompartmentStatus::kCutByFieldOfView;
  };
  const auto vol = [&](int16_t l) { return out.status[static_cast<size_t>(l)].volume_ml; };
  const auto c = [&](int16_t l) { return out.status[static_cast<size_t>(l)].centroid; };
  const auto name = [](int16_t l) { return std::string(label_name(l)); };
  for (int16_t l : {kLV, kRV, kLA, kRA}) {
    const Range r = kVolumeMl[static_cast<size_t>(l)];
    if (found(l) && (vol(l) < r.lo || vol(l) > r.hi))
      out.implausible.push_back({"volume", name(l) + " holds " + fmt(vol(l)) + " mL, outside the plausible " +
                                               fmt(r.lo) + "-" + fmt(r.hi) + " mL"});
  }
  for (const Ratio& q : kRatios) {
    if (!found(q.a) || !found(q.b)) continue;
    const double x = vol(q.a) / vol(q.b);
    if (x < q.lo || x > q.hi)
      out.implausible.push_back({"ratio", name(q.a) + " / " + name(q.b) + " volume ratio " + fmt(x) +
                                              " lies outside the plausible " + fmt(q.lo) + "-" + fmt(q.hi)});
  }
  if (hi.x >= lo.x) {
    const double extent = std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z});
    if (extent > kMaxChamberExtentMm)
      out.implausible.push_back({"extent", "the chambers span " + fmt(extent) + " mm, more than a heart's " +
                                               fmt(kMaxChamberExtentMm) + " mm"});
  }
  // Layout in patient axes (LPS: +x left, +y posterior): the left chambers lie left of the right
  // ones, and the LA is the most posterior chamber, behind the RV, the most anterior.
  const auto layout = [&](int16_t a, int16_t b, bool ok, const char* what) {
    if (found(a) && found(b) && !ok)
      out.implausible.push_back({"layout", name(a) + " does not lie " + what + " " + name(b) + " in patient axes"});
  };
  // Connections: an atrium opens into its ventricle through the atrioventricular valve, so the
  // two share a boundary wherever both are found. (The arterial valves are not checked yet: on
  // 1 mm grids an atrium's atom can hold the ventricle's outflow tract, docs/plausibility.md.)
  for (const auto& [a, v] : {std::pair<int16_t, int16_t>{kLA, kLV}, {kRA, kRV}})
    if (found(a) && found(v) && !touch[static_cast<size_t>(a)][static_cast<size_t>(v)])
      out.implausible.push_back({"connection", name(a) + " does not touch " + name(v) +
                                                   ": an atrium opens into its ventricle through its valve"});
  // The great arteries leave the ventricles' base upwards (the aortic root, the ascending aorta
  // and the pulmonary trunk rise above the base): each artery reaches higher than its ventricle.
  for (const auto& [artery, ventricle] : {std::pair<int16_t, int16_t>{kAO, kLV}, {kPA, kRV}})
    if (found(artery) && found(ventricle) && top[static_cast<size_t>(artery)] <= top[static_cast<size_t>(ventricle)])
      out.implausible.push_back({"layout",
                                 name(artery) + " does not reach above " + name(ventricle) +
                                     ": a great artery leaves its ventricle's base upwards",
                                 artery});
  // The atria lie below the great arteries' highest parts (the aortic arch, the pulmonary
  // trunk's bifurcation over the LA's roof): an atrium reaching above every artery found holds
  // an artery's lumen.
  double artery_top = -std::numeric_limits<double>::infinity();
  for (int16_t artery : {kAO, kPA})
    if (found(artery)) artery_top = std::max(artery_top, top[static_cast<size_t>(artery)]);
  for (int16_t atrium : {kLA, kRA})
    if (found(atrium) && top[static_cast<size_t>(atrium)] > artery_top &&
        artery_top > -std::numeric_limits<double>::infinity())
      out.implausible.push_back({"layout", name(atrium) +
                                               " reaches above the great arteries: the atria lie below the aortic "
                                               "arch and the pulmonary bifurcation"});
  layout(kLV, kRV, c(kLV).x > c(kRV).x, "left of");
  layout(kLA, kRA, c(kLA).x > c(kRA).x, "left of");
  layout(kLA, kRV, c(kLA).y > c(kRV).y, "posterior of");
  return out;
}

}  // namespace heartmesh
