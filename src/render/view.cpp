// The report's interactive 3-D view: reduced surfaces and the data the page edits (view.h).
#include "render/view.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <unordered_map>
#include <unordered_set>

#include "heartmesh/error.h"
#include "heartmesh/labels.h"
#include "render/raster.h"

// The page: web/src/view.js with three.js, bundled by esbuild at build time (CMakeLists.txt).
extern const char kViewBundle[];
extern const size_t kViewBundleSize;

namespace heartmesh::view {

std::string base64(const void* data, size_t n) {
  static const char* tbl = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  const auto* d = static_cast<const uint8_t*>(data);
  std::string out;
  out.reserve((n + 2) / 3 * 4);
  for (size_t i = 0; i < n; i += 3) {
    const uint32_t v = (static_cast<uint32_t>(d[i]) << 16) | (i + 1 < n ? static_cast<uint32_t>(d[i + 1]) << 8 : 0) |
                       (i + 2 < n ? d[i + 2] : 0);
    out += tbl[(v >> 18) & 63];
    out += tbl[(v >> 12) & 63];
    out += i + 1 < n ? tbl[(v >> 6) & 63] : '=';
    out += i + 2 < n ? tbl[v & 63] : '=';
  }
  return out;
}

namespace {

template <class T>
std::string array_b64(const std::vector<T>& v) {
  return base64(v.data(), v.size() * sizeof(T));
}

int32_t face_value(const SurfaceMesh& s, const std::vector<int32_t>& value, size_t f) {
  if (!value.empty()) return value[f];
  return s.labels.empty() ? 0 : s.labels[f];
}

ViewMesh whole(const SurfaceMesh& s, const std::vector<int32_t>& value) {
  ViewMesh out;
  for (const Vec3& p : s.vertices)
    for (double x : {p.x, p.y, p.z}) out.positions.push_back(static_cast<float>(x));
  for (size_t f = 0; f < s.triangles.size(); ++f) {
    for (int32_t v : s.triangles[f]) out.triangles.push_back(static_cast<uint32_t>(v));
    out.value.push_back(face_value(s, value, f));
  }
  return out;
}

/// One pass of vertex clustering with cubes of `cell` mm from `lo`.
ViewMesh cluster_once(const SurfaceMesh& s, const std::vector<int32_t>& value, const Vec3& lo, double cell) {
  const auto key = [&](const Vec3& p) {
    const auto q = [&](double x, double o) { return static_cast<uint64_t>(std::floor((x - o) / cell)) & 0x1fffff; };
    return q(p.x, lo.x) | (q(p.y, lo.y) << 21) | (q(p.z, lo.z) << 42);
  };
  // Cubes numbered in the order of their first vertex: the same input gives the same output.
  std::unordered_map<uint64_t, uint32_t> cube_of_key;
  std::vector<uint32_t> cube(s.vertices.size());
  for (size_t v = 0; v < s.vertices.size(); ++v)
    cube[v] = cube_of_key.emplace(key(s.vertices[v]), static_cast<uint32_t>(cube_of_key.size())).first->second;
  // Triangles across three cubes, each once (a sheet folded onto itself keeps both sides).
  ViewMesh out;
  std::vector<int64_t> used(cube_of_key.size(), -1);
  // A triangle's three cubes (rotated to start at the least) and its value: 16 bytes.
  struct KeyHash {
    size_t operator()(const std::array<uint32_t, 4>& k) const {
      uint64_t h = 0x9e3779b97f4a7c15ull;
      for (uint32_t x : k) h = (h ^ x) * 0xff51afd7ed558ccdull, h ^= h >> 32;
      return static_cast<size_t>(h);
    }
  };
  std::unordered_set<std::array<uint32_t, 4>, KeyHash> seen;
  std::vector<uint32_t> kept_cubes;
  for (size_t f = 0; f < s.triangles.size(); ++f) {
    std::array<uint32_t, 3> c{};
    for (int k = 0; k < 3; ++k)
      c[static_cast<size_t>(k)] = cube[static_cast<size_t>(s.triangles[f][static_cast<size_t>(k)])];
    if (c[0] == c[1] || c[1] == c[2] || c[0] == c[2]) continue;
    std::rotate(c.begin(), std::min_element(c.begin(), c.end()), c.end());
    const int32_t val = face_value(s, value, f);
    if (!seen.insert({c[0], c[1], c[2], static_cast<uint32_t>(val)}).second) continue;
    for (uint32_t x : c) {
      if (used[x] < 0) used[x] = static_cast<int64_t>(kept_cubes.size()), kept_cubes.push_back(x);
      out.triangles.push_back(static_cast<uint32_t>(used[x]));
    }
    out.value.push_back(val);
  }
  // Each kept cube's position: the mean of its vertices.
  std::vector<Vec3> sum(cube_of_key.size());
  std::vector<int32_t> count(cube_of_key.size(), 0);
  for (size_t v = 0; v < s.vertices.size(); ++v) sum[cube[v]] += s.vertices[v], ++count[cube[v]];
  for (uint32_t x : kept_cubes) {
    const Vec3 p = sum[x] / count[x];
    for (double c : {p.x, p.y, p.z}) out.positions.push_back(static_cast<float>(c));
  }
  return out;
}

}  // namespace

ViewMesh vertex_clustering(const SurfaceMesh& s, const std::vector<int32_t>& value, int64_t budget) {
  if (!value.empty() && value.size() != s.triangles.size())
    throw InvalidInput("vertex_clustering: one value per triangle expected");
  if (static_cast<int64_t>(s.triangles.size()) <= budget) return whole(s, value);
  double area = 0;
  for (const auto& t : s.triangles) {
    const Vec3 &a = s.vertices[static_cast<size_t>(t[0])], &b = s.vertices[static_cast<size_t>(t[1])],
               &c = s.vertices[static_cast<size_t>(t[2])];
    area += 0.5 * norm(cross(b - a, c - a));
  }
  Vec3 lo{std::numeric_limits<double>::max(), std::numeric_limits<double>::max(), std::numeric_limits<double>::max()};
  for (const Vec3& p : s.vertices) lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
  // A surface sampled on cubes of side c has about two triangles per c² of its area.
  double cell = std::sqrt(2.0 * area / static_cast<double>(budget));
  ViewMesh out = cluster_once(s, value, lo, cell);
  while (static_cast<int64_t>(out.value.size()) > budget) {
    cell *= 1.25;
    out = cluster_once(s, value, lo, cell);
  }
  return out;
}

nlohmann::json mesh_json(const ViewMesh& m) {
  return {{"positions", array_b64(m.positions)}, {"triangles", array_b64(m.triangles)}, {"values", array_b64(m.value)}};
}

nlohmann::json blood_view(const FlowComplex& fc, const Curation& cur, const Segmentation& seg,
                          const std::vector<int16_t>& tet_label) {
  nlohmann::json j;
  // The atoms: the kept maxima in ascending order, as segment() lists their assignments.
  std::vector<int32_t> atom_of(fc.maxima.size(), -1);
  nlohmann::json keys = nlohmann::json::array(), labels = nlohmann::json::array(), volumes = nlohmann::json::array();
  for (size_t m = 0; m < fc.maxima.size(); ++m) {
    if (cur.part[m] <= 0) continue;
    atom_of[m] = static_cast<int32_t>(labels.size());
    const Vec3& k = fc.maxima[m].center;
    for (double x : {k.x, k.y, k.z}) keys.push_back(x);
    labels.push_back(seg.label_of_maximum[m]);
    volumes.push_back(fc.maxima[m].volume / 1000.0);
  }
  if (labels.size() != seg.assignments.size())
    throw InvalidInput("view: the kept atoms differ from the segmentation's assignments");
  j["atoms"] = {{"keys", keys}, {"labels", labels}, {"volume_ml", volumes}};
  std::vector<int32_t> face_tet;
  const SurfaceMesh comp = labelled_faces(fc, tet_label, FaceRule::DifferentValue, &face_tet);
  std::vector<int32_t> face_atom(face_tet.size());
  for (size_t f = 0; f < face_tet.size(); ++f)
    face_atom[f] = atom_of[static_cast<size_t>(fc.manifold[static_cast<size_t>(face_tet[f])])];
  j["compartments"] = mesh_json(vertex_clustering(comp, face_atom));
  j["compartments_by"] = "atom";
  // Curation: every in-manifold it swept, its faces by maximum (compact index), and the saddles.
  const std::vector<char>& swept = cur.swept;
  if (swept.size() == fc.maxima.size()) {
    std::vector<int32_t> index(fc.maxima.size(), -1);
    std::vector<double> h, volume;
    std::vector<int8_t> part;
    for (size_t m = 0; m < fc.maxima.size(); ++m) {
      if (!swept[m]) continue;
      index[m] = static_cast<int32_t>(h.size());
      h.push_back(fc.maxima[m].h);
      volume.push_back(fc.maxima[m].volume);
      part.push_back(cur.part[m]);
    }
    std::vector<int16_t> in(fc.tets.size(), 0);
    for (size_t t = 0; t < fc.tets.size(); ++t) {
      const int32_t m = fc.manifold[t];
      in[t] = m >= 0 && swept[static_cast<size_t>(m)] ? 1 : 0;
    }
    const SurfaceMesh all = labelled_faces(fc, in, FaceRule::AgainstUnlabelled, &face_tet);
    std::vector<int32_t> face_max(face_tet.size());
    for (size_t f = 0; f < face_tet.size(); ++f)
      face_max[f] = index[static_cast<size_t>(fc.manifold[static_cast<size_t>(face_tet[f])])];
    std::vector<int32_t> pairs;
    std::vector<double> saddle_h;
    for (const auto& s : fc.saddles) {  // by h descending, as ManifoldHierarchy sweeps them
      if (!swept[static_cast<size_t>(s.a)] || !swept[static_cast<size_t>(s.b)]) continue;
      pairs.push_back(index[static_cast<size_t>(s.a)]);
      pairs.push_back(index[static_cast<size_t>(s.b)]);
      saddle_h.push_back(s.h);
    }
    j["curation"] = {{"surface", mesh_json(vertex_clustering(all, face_max))},
                     {"h", array_b64(h)},
                     {"volume_mm3", array_b64(volume)},
                     {"part", array_b64(part)},
                     {"saddles", array_b64(pairs)},
                     {"saddle_h", array_b64(saddle_h)},
                     {"rho_clean", cur.rho_clean},
                     {"rho_split", cur.rho_split},
                     {"sweep", nlohmann::json::array()}};
    for (const auto& s : cur.clean_sweep) j["curation"]["sweep"].push_back({s.rho, s.clusters});
  }
  return j;
}

nlohmann::json compartments_view(const SurfaceMesh& compartments) {
  return {{"compartments", mesh_json(vertex_clustering(compartments, {}))}, {"compartments_by", "label"}};
}

std::string view_section(const nlohmann::json& blood, const ViewSurfaces& surfaces, const nlohmann::json& recipe) {
  nlohmann::json data = blood.is_object() ? blood : nlohmann::json::object();
  for (const auto& [name, s] : {std::pair{"wall", surfaces.outer}, std::pair{"cut_vessels", surfaces.cut_vessels},
                                std::pair{"valves", surfaces.valves}})
    if (s && !s->triangles.empty()) data[name] = mesh_json(vertex_clustering(*s, {}));
  data["recipe"] = recipe;
  nlohmann::json names = nlohmann::json::array();
  for (int l = kLV; l <= kPA; ++l) names.push_back(std::string(label_name(l)));
  data["compartment_names"] = names;
  nlohmann::json colours = nlohmann::json::array();
  for (int l = 0; l <= kMyocardium; ++l) {
    const auto c = render::label_color(l);
    colours.push_back({c[0], c[1], c[2]});
  }
  data["label_colours"] = colours;
  // Inside <script>, "</script" would end the element and "<!--" change how it is parsed. In the
  // data "<" occurs in strings only, written "\u003c"; in the page's code, "<\/script" and
  // "<\!--", which JavaScript reads alike (both occur in strings or regular expressions only).
  const auto replaced = [](std::string s, const std::string& from, const std::string& to) {
    for (size_t p = 0; (p = s.find(from, p)) != std::string::npos; p += to.size()) s.replace(p, from.size(), to);
    return s;
  };
  std::string out =
      "<h2>3-D view</h2>\n<div id=\"hm-view\"></div>\n<script type=\"application/json\" id=\"hm-view-data\">";
  out += replaced(data.dump(), "<", "\\u003c");
  out += "</script>\n<script>";
  out += replaced(replaced(std::string(kViewBundle, kViewBundleSize), "</script", "<\\/script"), "<!--", "<\\!--");
  out += "</script>\n";
  return out;
}

}  // namespace heartmesh::view
