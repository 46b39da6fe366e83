#include "heartmesh/evaluate.h"

#include <sstream>

#include "heartmesh/error.h"
#include "heartmesh/labels.h"

namespace heartmesh {

namespace {

int16_t compartment_named(const std::string& name) {
  const int16_t l = compartment_from_name(name);
  if (l == 0) throw InvalidParameter("unknown compartment '" + name + "' (LV, RV, LA, RA, AO, PA)");
  return l;
}

/// Whether a reference voxel counts (bright enough where a CT and threshold are given).
bool counts(const EvaluateOptions& o, const Vec3& p) {
  return !o.ct || o.ct->at_point_or(p, -std::numeric_limits<float>::infinity()) >= o.min_hu;
}

/// Walks the reference grid: `label_of(ref value)` is the compartment a reference voxel stands
/// for (0 none); `want(l)` the compartments tallied.
template <class LabelOf, class Want>
void tally(const LabelMap& ours, const LabelMap& ref, const EvaluateOptions& o, LabelOf label_of, Want want,
           Evaluation& into) {
  const Grid& g = ref.grid;
  for (int64_t k = 0; k < g.size[2]; ++k)
    for (int64_t j = 0; j < g.size[1]; ++j)
      for (int64_t i = 0; i < g.size[0]; ++i) {
        const Vec3 p = g.to_physical({double(i), double(j), double(k)});
        int16_t r = label_of(ref.at(i, j, k));
        if (r > 0 && !counts(o, p)) r = -1;  // a dark reference voxel: neither counted nor held against us
        const int16_t l = ours.at_point_or(p, 0);
        for (int16_t c = kLV; c <= kPA; ++c) {
          if (!want(c)) continue;
          auto& a = into.compartments[static_cast<size_t>(c)];
          if (r == -1 && l == c) continue;
          a.ours += l == c;
          a.reference += r == c;
          a.both += l == c && r == c;
        }
      }
}

}  // namespace

ReferenceMapping reference_mapping(const std::string& spec) {
  if (spec == "heartmesh") return {{1, kLV}, {2, kRV}, {3, kLA}, {4, kRA}, {5, kAO}, {6, kPA}};
  if (spec == "mmwhs") return {{500, kLV}, {600, kRV}, {420, kLA}, {550, kRA}, {820, kAO}, {850, kPA}};
  if (spec == "totalsegmentator") return {{3, kLV}, {5, kRV}, {2, kLA}, {4, kRA}, {6, kAO}, {7, kPA}};
  ReferenceMapping m;
  std::stringstream ss(spec);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const auto eq = item.find('=');
    if (eq == std::string::npos || eq == 0)
      throw InvalidParameter("bad reference mapping entry '" + item +
                             "' (expected heartmesh, mmwhs, totalsegmentator or e.g. 500=LV,600=RV)");
    try {
      m[std::stoi(item.substr(0, eq))] = compartment_named(item.substr(eq + 1));
    } catch (const std::logic_error&) {
      throw InvalidParameter("bad reference label in '" + item + "'");
    }
  }
  if (m.empty()) throw InvalidParameter("empty reference mapping");
  return m;
}

void evaluate_against(const LabelMap& ours, const LabelMap& reference, const ReferenceMapping& mapping,
                      const EvaluateOptions& options, Evaluation& into) {
  std::array<bool, 7> named{};
  for (const auto& [v, l] : mapping) named[static_cast<size_t>(l)] = true;
  for (const int16_t v : reference.data) {
    const auto it = mapping.find(v);
    if (it != mapping.end()) into.compartments[static_cast<size_t>(it->second)].in_reference = true;
  }
  const auto label_of = [&](int16_t v) -> int16_t {
    const auto it = mapping.find(v);
    return it == mapping.end() ? int16_t(0) : it->second;
  };
  tally(
      ours, reference, options, label_of, [&](int16_t c) { return named[static_cast<size_t>(c)]; }, into);
}

void evaluate_mask(const LabelMap& ours, const LabelMap& mask, int16_t label, const EvaluateOptions& options,
                   Evaluation& into) {
  if (!is_compartment(label)) throw InvalidParameter("a reference mask must name a compartment (LV .. PA)");
  for (const int16_t v : mask.data)
    if (v != 0) {
      into.compartments[static_cast<size_t>(label)].in_reference = true;
      break;
    }
  tally(
      ours, mask, options, [&](int16_t v) { return v != 0 ? label : int16_t(0); },
      [&](int16_t c) { return c == label; }, into);
}

std::vector<int16_t> Evaluation::misnamed() const {
  std::vector<int16_t> out;
  for (int16_t l = kLV; l <= kPA; ++l) {
    const auto& a = compartments[static_cast<size_t>(l)];
    if (a.ours > 0 && a.inside() < 0.5) out.push_back(l);
  }
  return out;
}

nlohmann::json Evaluation::to_json() const {
  nlohmann::json j = nlohmann::json::object();
  for (int l = kLV; l <= kPA; ++l) {
    const auto& a = compartments[static_cast<size_t>(l)];
    if (!a.in_reference && a.ours == 0 && a.reference == 0) continue;
    j[std::string(label_name(l))] = {{"dice", a.dice()},
                                     {"inside", a.inside()},
                                     {"ours_voxels", a.ours},
                                     {"reference_voxels", a.reference},
                                     {"in_reference", a.in_reference}};
  }
  nlohmann::json mis = nlohmann::json::array();
  for (int16_t l : misnamed()) mis.push_back(std::string(label_name(l)));
  return {{"compartments", j}, {"misnamed", mis}};
}

}  // namespace heartmesh
