#include "heartmesh/segmentation_input.h"

#include <fstream>
#include <set>

#include <nlohmann/json.hpp>

#include "heartmesh/error.h"
#include "heartmesh/labels.h"
#include "heartmesh/parallel.h"
#include "heartmesh/preprocess.h"
#include "heartmesh/stuff.h"

namespace heartmesh {

namespace {

/// A structure's name -> heartmesh label: ours, TotalSegmentator's (heartchambers_highres) and
/// "ignore" (kBackground).
bool label_named(const std::string& name, int16_t& out) {
  static const std::map<std::string, int16_t> kNames = {
      {"LV", kLV},
      {"RV", kRV},
      {"LA", kLA},
      {"RA", kRA},
      {"AO", kAO},
      {"PA", kPA},
      {"myocardium", kMyocardium},
      {"heart_myocardium", kMyocardium},
      {"ventricle_left", kLV},
      {"heart_ventricle_left", kLV},
      {"ventricle_right", kRV},
      {"heart_ventricle_right", kRV},
      {"atrium_left", kLA},
      {"heart_atrium_left", kLA},
      {"atrium_right", kRA},
      {"heart_atrium_right", kRA},
      {"aorta", kAO},
      {"pulmonary_artery", kPA},
      {"ignore", kBackground},
  };
  const auto it = kNames.find(name);
  if (it == kNames.end()) return false;
  out = it->second;
  return true;
}

SegmentationTable table_from_file(const std::string& path) {
  std::ifstream is(path);
  if (!is) throw IoError("cannot read label table " + path);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(is);
  } catch (const nlohmann::json::exception&) {
    throw InvalidParameter("label table " + path + " is not valid JSON");
  }
  if (!j.is_object() || j.empty())
    throw InvalidParameter("label table " + path + " must be a JSON object {\"<value>\": \"<name>\", ...}");
  SegmentationTable t{path, {}};
  for (const auto& [key, value] : j.items()) {
    size_t used = 0;
    int v = 0;
    try {
      v = std::stoi(key, &used);
    } catch (const std::logic_error&) {
      used = 0;
    }
    std::string where = "label table " + path;
    if (used != key.size() || v <= 0 || v > 32767)
      throw InvalidParameter(where.append(": '").append(key).append("' is not a label value (1-32767)"));
    int16_t l = 0;
    if (!value.is_string() || !label_named(value.get<std::string>(), l))
      throw InvalidParameter(where.append(": label ")
                                 .append(key)
                                 .append(" names '")
                                 .append(value.is_string() ? value.get<std::string>() : value.dump())
                                 .append("' (expected LV, RV, LA, RA, AO, PA, myocardium, a TotalSegmentator "
                                         "heart name or ignore)"));
    t.label_of[v] = l;
  }
  return t;
}

}  // namespace

SegmentationTable segmentation_table(const std::string& spec) {
  if (spec == "totalsegmentator")
    return {spec, {{1, kMyocardium}, {2, kLA}, {3, kLV}, {4, kRA}, {5, kRV}, {6, kAO}, {7, kPA}}};
  if (spec == "mmwhs")
    return {spec, {{205, kMyocardium}, {420, kLA}, {500, kLV}, {550, kRA}, {600, kRV}, {820, kAO}, {850, kPA}}};
  if (spec == "heartmesh")
    return {spec, {{kLV, kLV}, {kRV, kRV}, {kLA, kLA}, {kRA, kRA}, {kAO, kAO}, {kPA, kPA}, {kMyocardium, kMyocardium}}};
  if (spec.size() > 5 && spec.substr(spec.size() - 5) == ".json") return table_from_file(spec);
  throw InvalidParameter("unknown label table '" + spec +
                         "' (expected totalsegmentator, mmwhs, heartmesh or a .json file)");
}

SegmentationInput renumber_segmentation(const LabelMap& seg, const SegmentationTable& t, const std::string& what) {
  // Every value the map holds must be in the table: a label the table does not know may be a
  // compartment under another numbering, and silently dropping it would lose a chamber.
  std::array<int16_t, 65536> to{};
  std::array<char, 65536> known{};
  known[32768] = 1;  // 0, background
  for (const auto& [v, l] : t.label_of) {
    to[static_cast<size_t>(v + 32768)] = l;
    known[static_cast<size_t>(v + 32768)] = 1;
  }
  SegmentationInput out;
  out.table = t.name;
  out.source = what;
  out.labels = LabelMap(seg.grid, 0);
  for (size_t i = 0; i < seg.data.size(); ++i) {
    const auto k = static_cast<size_t>(seg.data[i] + 32768);
    if (!known[k]) {
      std::set<int> found;
      for (const int16_t v : seg.data)
        if (!known[static_cast<size_t>(v + 32768)]) found.insert(v);
      std::string msg = what + (found.size() > 1 ? " holds labels" : " holds label");
      bool first = true;
      for (const int v : found) {
        msg.append(first ? " " : ", ").append(std::to_string(v));
        first = false;
      }
      msg.append(" that the ")
          .append(t.name)
          .append(" label table does not name (give --label-table a JSON file that does)");
      throw InvalidInput(msg);
    }
    const int16_t l = to[k];
    out.labels.data[i] = l;
    ++out.voxels[static_cast<size_t>(l)];
  }
  for (int l = kLV; l <= kPA; ++l)
    if (out.voxels[static_cast<size_t>(l)] == 0) out.missing.emplace_back(label_name(l));
  if (out.missing.size() == kCompartmentCount)
    throw InvalidInput(what + " holds no compartment of the " + t.name + " label table (is it the right table?)");
  return out;
}

namespace {

/// Each compartment voxel keeps its label; a background voxel within `layers` 6-neighbour steps of
/// one takes a neighbour's (in a fixed order, layer by layer: the same whatever the threads).
LabelMap grown(const LabelMap& labels, int layers) {
  LabelMap cur = labels;
  for (int k = 0; k < layers; ++k) {
    LabelMap next = cur;
    const Grid& g = cur.grid;
    parallel_for(g.size[2], 1, [&](long z0, long z1) {
      for (int64_t z = z0; z < z1; ++z)
        for (int64_t y = 0; y < g.size[1]; ++y)
          for (int64_t x = 0; x < g.size[0]; ++x) {
            if (is_compartment(cur.at(x, y, z))) continue;
            const std::array<std::array<int64_t, 3>, 6> nb = {
                {{x - 1, y, z}, {x + 1, y, z}, {x, y - 1, z}, {x, y + 1, z}, {x, y, z - 1}, {x, y, z + 1}}};
            for (const auto& v : nb)
              if (g.contains(v) && is_compartment(cur.at(v))) {
                next.data[static_cast<size_t>(g.index(x, y, z))] = cur.at(v);
                break;
              }
          }
    });
    cur = std::move(next);
  }
  return cur;
}

}  // namespace

SegmentationPool segmentation_pool(const LabelMap& labels) {
  const Grid& g = labels.grid;
  Volume indicator(g, 0.f);
  for (size_t i = 0; i < labels.data.size(); ++i) indicator.data[i] = is_compartment(labels.data[i]) ? 1.f : 0.f;
  const double max_spacing = std::max({g.spacing.x, g.spacing.y, g.spacing.z});
  const Volume smooth = gaussian_smooth(indicator, 0.5 * max_spacing);
  SegmentationPool pool;
  pool.surface = extract_surface(closed_at_border(smooth, 0.5), 0.5);
  pool.flow = build_flow(pool.surface);
  const Field f = grid_field(smooth);
  const LabelMap near = grown(labels, 2);
  const FlowComplex& fc = pool.flow;
  pool.tet_label.assign(fc.tets.size(), 0);
  parallel_for(static_cast<long>(fc.tets.size()), 1 << 12, [&](long b, long e) {
    for (long t = b; t < e; ++t) {
      const auto& tet = fc.tets[static_cast<size_t>(t)];
      Vec3 c{};
      for (const int32_t v : tet) c = c + fc.points[static_cast<size_t>(v)];
      c = c / 4.0;
      if (f.f(c) < 0.5) continue;
      const int16_t l = near.at_point_or(c, 0);
      pool.tet_label[static_cast<size_t>(t)] = is_compartment(l) ? l : 0;
    }
  });
  return pool;
}

}  // namespace heartmesh
