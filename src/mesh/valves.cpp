#include "heartmesh/valves.h"

#include <algorithm>
#include <cmath>

#include "heartmesh/labels.h"

namespace heartmesh {

namespace {

struct ValveDef {
  const char* name;
  int16_t tag, from, to;
  DiameterRange adult_mm;  ///< anatomical_diameter_mm
};
// Adult ranges of the opening's equivalent diameter, from a small adult's annulus to a dilated
// one (the figures and their sources: docs/stuffing.md, "Valve planes").
constexpr std::array<ValveDef, 4> kValves = {{{"mitral", kMitralTag, kLA, kLV, {24, 50}},
                                              {"tricuspid", kTricuspidTag, kRA, kRV, {24, 55}},
                                              {"aortic", kAorticTag, kLV, kAO, {17, 32}},
                                              {"pulmonary", kPulmonaryTag, kRV, kPA, {15, 32}}}};

/// A face of a tetrahedron: its sorted vertex ids, the tetrahedron, the vertex opposite it.
struct TetFace {
  std::array<int32_t, 3> key;
  int32_t tet, opposite;
  bool operator<(const TetFace& o) const { return key != o.key ? key < o.key : tet < o.tet; }
};

}  // namespace

bool joined_by_a_valve(int16_t a, int16_t b) {
  return a == b || std::any_of(kValves.begin(), kValves.end(), [&](const ValveDef& d) {
           return (a == d.from && b == d.to) || (a == d.to && b == d.from);
         });
}

int16_t annulus_tag(int16_t a, int16_t b) {
  for (const ValveDef& d : kValves)
    if ((a == d.from && b == d.to) || (a == d.to && b == d.from)) return static_cast<int16_t>(d.tag + 10);
  return 0;
}

DiameterRange anatomical_diameter_mm(int16_t valve_tag) {
  for (const ValveDef& d : kValves)
    if (valve_tag == d.tag) return d.adult_mm;
  return {};
}

std::string valve_tag_name(int16_t tag) {
  for (const ValveDef& d : kValves) {
    if (tag == d.tag) return d.name;
    if (tag == d.tag + 10) return std::string(d.name) + "_annulus";
  }
  return "";
}

std::vector<ValvePlane> valve_planes(const TetMesh& m) {
  // Only faces whose three vertices each touch two compartments can lie between two: the
  // vertices' labels first, so the face list stays the size of the interfaces, not the mesh.
  constexpr int16_t kNone = -1, kMixed = -2;
  std::vector<int16_t> vertex_label(m.vertices.size(), kNone);
  for (size_t t = 0; t < m.tets.size(); ++t)
    for (int32_t v : m.tets[t]) {
      int16_t& l = vertex_label[static_cast<size_t>(v)];
      l = l == kNone || l == m.tet_labels[t] ? m.tet_labels[t] : kMixed;
    }
  std::vector<TetFace> faces;
  for (size_t t = 0; t < m.tets.size(); ++t) {
    const auto& q = m.tets[t];
    for (int i = 0; i < 4; ++i) {
      std::array<int32_t, 3> f{};
      int n = 0;
      for (int j = 0; j < 4; ++j)
        if (j != i) f[static_cast<size_t>(n++)] = q[static_cast<size_t>(j)];
      if (std::all_of(f.begin(), f.end(), [&](int32_t v) { return vertex_label[static_cast<size_t>(v)] == kMixed; })) {
        std::sort(f.begin(), f.end());
        faces.push_back({f, static_cast<int32_t>(t), q[static_cast<size_t>(i)]});
      }
    }
  }
  std::sort(faces.begin(), faces.end());
  std::vector<ValvePlane> out;
  for (const ValveDef& d : kValves) {
    ValvePlane v;
    v.name = d.name, v.tag = d.tag, v.from = d.from, v.to = d.to;
    out.push_back(v);
  }
  Vec3 vector_area[4]{}, moment[4]{};
  for (size_t i = 0; i + 1 < faces.size(); ++i) {
    if (faces[i].key != faces[i + 1].key) continue;
    const TetFace& a = faces[i];
    const TetFace& b = faces[i + 1];
    ++i;
    const int16_t la = m.tet_labels[static_cast<size_t>(a.tet)], lb = m.tet_labels[static_cast<size_t>(b.tet)];
    for (size_t k = 0; k < kValves.size(); ++k) {
      const ValveDef& d = kValves[k];
      if (!((la == d.from && lb == d.to) || (la == d.to && lb == d.from))) continue;
      const TetFace& up = la == d.from ? a : b;  // the upstream tetrahedron's face
      std::array<int32_t, 3> f = up.key;
      const Vec3 &p0 = m.vertices[static_cast<size_t>(f[0])], &p1 = m.vertices[static_cast<size_t>(f[1])],
                 &p2 = m.vertices[static_cast<size_t>(f[2])];
      Vec3 n = cross(p1 - p0, p2 - p0) * 0.5;  // area-weighted normal
      // Out of the upstream tetrahedron: away from its vertex opposite the face.
      if (dot(n, m.vertices[static_cast<size_t>(up.opposite)] - p0) > 0) {
        std::swap(f[1], f[2]);
        n = n * -1.0;
      }
      const double area = norm(n);
      ValvePlane& v = out[k];
      v.faces.push_back(f);
      v.area_mm2 += area;
      vector_area[k] += n;
      moment[k] += (p0 + p1 + p2) * (area / 3.0);
    }
  }
  for (size_t k = 0; k < out.size(); ++k) {
    ValvePlane& v = out[k];
    if (v.faces.empty()) continue;
    v.disc_area_mm2 = norm(vector_area[k]);
    v.centroid = moment[k] / v.area_mm2;
    if (v.disc_area_mm2 > 0) v.normal = vector_area[k] / v.disc_area_mm2;
  }
  return out;
}

}  // namespace heartmesh
