// report.html: pictures (software-rendered PNG, embedded as data URIs) and plots (inline SVG).
#include "heartmesh/report.h"

#include <png.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include "core/atomic_file.h"
#include "heartmesh/error.h"
#include "heartmesh/fibres.h"
#include "heartmesh/labels.h"
#include "render/raster.h"
#include "render/view.h"

namespace heartmesh {
namespace fs = std::filesystem;
using nlohmann::json;
using Picture = render::Image;

namespace {

void png_to(const std::vector<uint8_t>& rgb, int w, int h, std::vector<uint8_t>& out) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    throw IoError("PNG encoding failed");
  }
  png_set_write_fn(
      png, &out,
      [](png_structp p, png_bytep data, png_size_t n) {
        auto* o = static_cast<std::vector<uint8_t>*>(png_get_io_ptr(p));
        o->insert(o->end(), data, data + n);
      },
      nullptr);
  png_set_IHDR(png, info, static_cast<png_uint_32>(w), static_cast<png_uint_32>(h), 8, PNG_COLOR_TYPE_RGB,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  for (int y = 0; y < h; ++y) png_write_row(png, const_cast<png_bytep>(rgb.data() + static_cast<size_t>(3 * w * y)));
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
}

Vec3 box_lo(const std::vector<Vec3>& v) {
  Vec3 lo{1e300, 1e300, 1e300};
  for (const auto& p : v)
    for (int a = 0; a < 3; ++a) lo[a] = std::min(lo[a], p[a]);
  return lo;
}
Vec3 box_hi(const std::vector<Vec3>& v) {
  Vec3 hi{-1e300, -1e300, -1e300};
  for (const auto& p : v)
    for (int a = 0; a < 3; ++a) hi[a] = std::max(hi[a], p[a]);
  return hi;
}
/// Grows the box [lo, hi] to hold mesh `m` (nothing for a missing or empty mesh).
void widen_box(Vec3& lo, Vec3& hi, const SurfaceMesh* m) {
  if (!m || m->empty()) return;
  const Vec3 a = box_lo(m->vertices), b = box_hi(m->vertices);
  for (int x = 0; x < 3; ++x) {
    lo[x] = std::min(lo[x], a[x]);
    hi[x] = std::max(hi[x], b[x]);
  }
}

/// Anterior view (patient facing the viewer): right = +x (patient left on the image right),
/// up = +z, depth = +y.
render::Camera anterior(const Vec3& lo, const Vec3& hi) { return {{1, 0, 0}, {0, 0, 1}, {0, 1, 0}, lo, hi}; }
/// Posterior view (the patient's back to the viewer): right = -x (patient right on the image
/// right), up = +z, depth = -y. The atria and the pulmonary veins lie at the back.
render::Camera posterior(const Vec3& lo, const Vec3& hi) { return {{-1, 0, 0}, {0, 0, 1}, {0, -1, 0}, lo, hi}; }

Picture surface_picture(const std::vector<const SurfaceMesh*>& meshes,
                        const std::vector<std::function<std::array<uint8_t, 3>(int)>>& colour,
                        const render::Camera& cam) {
  Picture img(440, 440, 255);
  for (size_t m = 0; m < meshes.size(); ++m) {
    if (!meshes[m] || meshes[m]->triangles.empty()) continue;
    std::vector<std::array<uint8_t, 3>> c(meshes[m]->triangles.size());
    for (size_t t = 0; t < c.size(); ++t) c[t] = colour[m](meshes[m]->labels.empty() ? 0 : meshes[m]->labels[t]);
    render::draw_triangles(img, cam, meshes[m]->vertices, meshes[m]->triangles, c);
  }
  return img;
}

/// The faces of the tetrahedra kept by `keep`, that are not shared by two kept tetrahedra.
void cut_faces(const TetMesh& m, const std::function<bool(const Vec3&)>& keep,
               std::vector<std::array<int32_t, 3>>& tris, std::vector<std::array<uint8_t, 3>>& cols) {
  TetMesh kept;
  kept.vertices = m.vertices;
  for (size_t t = 0; t < m.tets.size(); ++t) {
    Vec3 c{};
    for (int32_t v : m.tets[t]) c += m.vertices[static_cast<size_t>(v)];
    if (!keep(c / 4.0)) continue;
    kept.tets.push_back(m.tets[t]);
    kept.tet_labels.push_back(m.tet_labels[t]);
  }
  std::vector<int32_t> tet;
  tris = boundary_faces(kept, &tet);
  cols.resize(tris.size());
  for (size_t i = 0; i < tris.size(); ++i) cols[i] = render::label_color(kept.tet_labels[static_cast<size_t>(tet[i])]);
}

/// A CT slice through `centre` spanning two LPS axes (a, b; b downward), with label overlay and
/// the outer-wall contour; sampled in physical space, so any voxel order shows the same picture.
Picture slice_picture(const Volume& ct, const LabelMap* labels, const DistanceVolume* d, const Vec3& centre, int a,
                      int b, bool b_down_is_minus) {
  const auto& g = ct.grid;
  Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  for (int c = 0; c < 8; ++c) {
    const Vec3 p = g.to_physical({double((c & 1) * (g.size[0] - 1)), double(((c >> 1) & 1) * (g.size[1] - 1)),
                                  double(((c >> 2) & 1) * (g.size[2] - 1))});
    for (int x = 0; x < 3; ++x) {
      lo[x] = std::min(lo[x], p[x]);
      hi[x] = std::max(hi[x], p[x]);
    }
  }
  const double px = std::max(hi[a] - lo[a], hi[b] - lo[b]) / 440.0;  // upsampled to the picture size
  const int W = static_cast<int>((hi[a] - lo[a]) / px) + 1, H = static_cast<int>((hi[b] - lo[b]) / px) + 1;
  Picture img(W, H, 0);
  const auto at = [&](const auto& vol, const Vec3& p, bool& ok) {
    const auto v = vol.grid.nearest_voxel(p);
    ok = vol.grid.contains(v);
    return ok ? vol.at(v) : decltype(vol.at(0, 0, 0))(0);
  };
  std::vector<float> gval(static_cast<size_t>(W * H), 1e9f);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      Vec3 p = centre;
      p[a] = lo[a] + x * px;
      p[b] = b_down_is_minus ? hi[b] - y * px : lo[b] + y * px;
      bool ok = false;
      const float hu = at(ct, p, ok);
      if (!ok) continue;
      const double gray = std::clamp((hu + 200.0) / 900.0, 0.0, 1.0) * 255;
      std::array<double, 3> c{gray, gray, gray};
      if (labels) {
        bool lok = false;
        const int16_t l = at(*labels, p, lok);
        if (lok && l > 0) {
          const auto lc = render::label_color(l);
          for (int k = 0; k < 3; ++k)
            c[static_cast<size_t>(k)] = 0.45 * c[static_cast<size_t>(k)] + 0.55 * lc[static_cast<size_t>(k)];
        }
      }
      if (d) {
        bool gok = false;
        const float gv = at(d->g, p, gok);
        if (gok) gval[static_cast<size_t>(y * W + x)] = gv;
      }
      img.set(x, y, {static_cast<uint8_t>(c[0]), static_cast<uint8_t>(c[1]), static_cast<uint8_t>(c[2])});
    }
  if (d)  // outer-wall contour: pixels where g crosses iso towards a neighbour
    for (int y = 0; y + 1 < H; ++y)
      for (int x = 0; x + 1 < W; ++x) {
        const float g0 = gval[static_cast<size_t>(y * W + x)], g1 = gval[static_cast<size_t>(y * W + x + 1)],
                    g2 = gval[static_cast<size_t>((y + 1) * W + x)];
        if (g0 > 1e8f) continue;
        if ((g0 < d->iso) != (g1 < d->iso) || (g0 < d->iso) != (g2 < d->iso)) img.set(x, y, {255, 255, 0});
      }
  return img;
}

/// The label colours as a row of swatches (every picture and cut uses them).
std::string colour_legend() {
  std::string out = "<p class=\"legend\">Colours:";
  for (int l = 1; l <= 7; ++l) {
    const auto c = render::label_color(l);
    char hex[8];
    std::snprintf(hex, sizeof hex, "#%02x%02x%02x", c[0], c[1], c[2]);
    out += " <span style=\"display:inline-block;width:12px;height:12px;background:" + std::string(hex) + "\"></span> " +
           std::string(label_name(l));
  }
  return out + "</p>\n";
}

std::string img_tag(const std::string& id, const Picture& im, const std::string& caption) {
  std::vector<uint8_t> png;
  png_to(im.rgb, im.w, im.h, png);
  return "<figure><img id=\"" + id + "\" alt=\"" + caption + "\" src=\"data:image/png;base64," +
         view::base64(png.data(), png.size()) + "\"><figcaption>" + caption + "</figcaption></figure>\n";
}

/// Axis tick text: three significant digits (1.54e+06 style for large counts).
std::string tick(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", v);
  return b;
}

std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) o += c == '<' ? "&lt;" : c == '>' ? "&gt;" : c == '&' ? "&amp;" : std::string(1, c);
  return o;
}

/// A line plot (x log scale) with optional vertical markers, as SVG.
std::string svg_lines(const std::string& id, const std::string& title,
                      const std::vector<std::pair<std::string, std::vector<std::pair<double, double>>>>& series,
                      const std::vector<std::pair<std::string, double>>& markers, const std::string& xlabel,
                      const std::string& ylabel, bool logx) {
  const double W = 460, H = 280, L = 72, R = 15, T = 30, B = 40;
  double x0 = 1e300, x1 = -1e300, y1 = 0;
  for (const auto& [n, s] : series)
    for (const auto& [x, y] : s) {
      x0 = std::min(x0, logx ? std::log(x) : x);
      x1 = std::max(x1, logx ? std::log(x) : x);
      y1 = std::max(y1, y);
    }
  if (!(x1 > x0)) x1 = x0 + 1;
  if (!(y1 > 0)) y1 = 1;
  const auto X = [&](double x) { return L + (W - L - R) * ((logx ? std::log(x) : x) - x0) / (x1 - x0); };
  const auto Y = [&](double y) { return H - B - (H - T - B) * y / y1; };
  std::ostringstream o;
  o << "<svg id=\"" << id << "\" width=\"" << W << "\" height=\"" << H
    << "\" xmlns=\"http://www.w3.org/2000/svg\" font-size=\"11\">"
    << "<text x=\"" << W / 2 << "\" y=\"16\" text-anchor=\"middle\" font-weight=\"bold\">" << esc(title) << "</text>"
    << "<line x1=\"" << L << "\" y1=\"" << H - B << "\" x2=\"" << W - R << "\" y2=\"" << H - B
    << "\" stroke=\"black\"/>"
    << "<line x1=\"" << L << "\" y1=\"" << T << "\" x2=\"" << L << "\" y2=\"" << H - B << "\" stroke=\"black\"/>"
    << "<text x=\"" << W / 2 << "\" y=\"" << H - 8 << "\" text-anchor=\"middle\">" << esc(xlabel) << "</text>"
    << "<text x=\"12\" y=\"" << H / 2 << "\" transform=\"rotate(-90 12 " << H / 2 << ")\" text-anchor=\"middle\">"
    << esc(ylabel) << "</text>";
  for (int k = 0; k <= 4; ++k) {
    const double y = y1 * k / 4;
    o << "<text x=\"" << L - 4 << "\" y=\"" << Y(y) + 4 << "\" text-anchor=\"end\">" << tick(y) << "</text>";
  }
  for (double xv : {1.0, 2.0, 5.0, 10.0, 20.0, 40.0})
    if ((logx ? std::log(xv) : xv) >= x0 && (logx ? std::log(xv) : xv) <= x1)
      o << "<text x=\"" << X(xv) << "\" y=\"" << H - B + 14 << "\" text-anchor=\"middle\">" << xv << "</text>";
  const char* colours[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd"};
  int ci = 0;
  for (const auto& [name, s] : series) {
    o << "<polyline fill=\"none\" stroke=\"" << colours[ci % 4] << "\" stroke-width=\"1.8\" points=\"";
    for (const auto& [x, y] : s) o << X(x) << "," << Y(y) << " ";
    o << "\"/><text x=\"" << W - R - 4 << "\" y=\"" << H - B - 8 - 14 * ci << "\" text-anchor=\"end\" fill=\""
      << colours[ci % 4] << "\">" << esc(name) << "</text>";
    ++ci;
  }
  for (const auto& [name, x] : markers)
    o << "<line x1=\"" << X(x) << "\" y1=\"" << T << "\" x2=\"" << X(x) << "\" y2=\"" << H - B
      << "\" stroke=\"#555\" stroke-dasharray=\"4 3\"/>"
      << "<text x=\"" << X(x) + 3 << "\" y=\"" << T + 10 << "\">" << esc(name) << "</text>";
  o << "</svg>\n";
  return o.str();
}

/// A bar chart, with optional whiskers (lo, hi) and reference ticks, as SVG.
std::string svg_bars(const std::string& id, const std::string& title, const std::vector<std::string>& names,
                     const std::vector<double>& values, const std::vector<std::pair<double, double>>& whiskers,
                     const std::vector<double>& reference, const std::string& ylabel) {
  const double W = 460, H = 280, L = 72, R = 15, T = 30, B = 40;
  double y1 = 0;
  for (double v : values) y1 = std::max(y1, v);
  for (const auto& w : whiskers) y1 = std::max(y1, w.second);
  for (double r : reference) y1 = std::max(y1, r);
  if (!(y1 > 0)) y1 = 1;
  y1 *= 1.1;
  const auto Y = [&](double y) { return H - B - (H - T - B) * y / y1; };
  const double bw = (W - L - R) / std::max<size_t>(1, names.size());
  std::ostringstream o;
  o << "<svg id=\"" << id << "\" width=\"" << W << "\" height=\"" << H
    << "\" xmlns=\"http://www.w3.org/2000/svg\" font-size=\"11\">"
    << "<text x=\"" << W / 2 << "\" y=\"16\" text-anchor=\"middle\" font-weight=\"bold\">" << esc(title) << "</text>"
    << "<line x1=\"" << L << "\" y1=\"" << H - B << "\" x2=\"" << W - R << "\" y2=\"" << H - B
    << "\" stroke=\"black\"/>"
    << "<text x=\"12\" y=\"" << H / 2 << "\" transform=\"rotate(-90 12 " << H / 2 << ")\" text-anchor=\"middle\">"
    << esc(ylabel) << "</text>";
  for (int k = 0; k <= 4; ++k)
    o << "<text x=\"" << L - 4 << "\" y=\"" << Y(y1 * k / 4) + 4 << "\" text-anchor=\"end\">" << tick(y1 * k / 4)
      << "</text>";
  for (size_t i = 0; i < names.size(); ++i) {
    const double x = L + bw * i + bw * 0.15, w = bw * 0.7;
    o << "<rect x=\"" << x << "\" y=\"" << Y(values[i]) << "\" width=\"" << w << "\" height=\"" << H - B - Y(values[i])
      << "\" fill=\"#4c78a8\"/>"
      << "<text x=\"" << x + w / 2 << "\" y=\"" << H - B + 14 << "\" text-anchor=\"middle\">" << esc(names[i])
      << "</text>";
    if (i < whiskers.size())
      o << "<line x1=\"" << x + w / 2 << "\" y1=\"" << Y(whiskers[i].first) << "\" x2=\"" << x + w / 2 << "\" y2=\""
        << Y(whiskers[i].second) << "\" stroke=\"black\"/>";
    if (i < reference.size())
      o << "<line x1=\"" << x - 3 << "\" y1=\"" << Y(reference[i]) << "\" x2=\"" << x + w + 3 << "\" y2=\""
        << Y(reference[i]) << "\" stroke=\"#d62728\" stroke-width=\"2\"/>";
  }
  o << "</svg>\n";
  return o.str();
}

}  // namespace

const std::vector<std::string>& report_pictures() {
  static const std::vector<std::string> p = {"slice_axial",
                                             "slice_coronal",
                                             "slice_sagittal",
                                             "initial_surface",
                                             "curated_model",
                                             "compartments",
                                             "compartments_posterior",
                                             "muscle_wall",
                                             "mesh_cut_axial",
                                             "mesh_cut_coronal",
                                             "ventricles_fibres",
                                             "plot_rho",
                                             "plot_dihedral",
                                             "plot_thickness",
                                             "plot_timing"};
  return p;
}

namespace {

/// The box the pictures frame: the outer wall's, else the compartments', else the curated heart's.
struct Frame {
  Vec3 lo{-50, -50, -50}, hi{50, 50, 50};
  Vec3 centre() const { return (lo + hi) * 0.5; }
};

Frame heart_frame(const ReportInputs& in) {
  Frame f;
  const SurfaceMesh* frame = in.compartments && !in.compartments->empty() ? in.compartments : in.curated;
  if (frame && !frame->empty()) {
    f.lo = box_lo(frame->vertices);
    f.hi = box_hi(frame->vertices);
  }
  if (in.outer && !in.outer->empty()) {
    f.lo = box_lo(in.outer->vertices);
    f.hi = box_hi(in.outer->vertices);
  }
  return f;
}

/// The CT slices through the frame's centre, with the compartments and the outer wall.
void slices_section(std::ostringstream& body, const ReportInputs& in, const Vec3& centre) {
  body << "<h2>CT slices with compartments and the outer wall (yellow)</h2>" << colour_legend()
       << "<div class=\"row\">";
  if (in.ct) {
    body << img_tag("slice_axial", slice_picture(*in.ct, in.labels, in.distance, centre, 0, 1, false),
                    "axial (patient right on the left, anterior up)");
    body << img_tag("slice_coronal", slice_picture(*in.ct, in.labels, in.distance, centre, 0, 2, true),
                    "coronal (superior up)");
    body << img_tag("slice_sagittal", slice_picture(*in.ct, in.labels, in.distance, centre, 1, 2, true),
                    "sagittal (anterior left)");
  }
}

/// The models from the front (and behind), each stage's surfaces and the wall mesh cut open.
/// The helix angle's colour: blue at -60 degrees through green to red at +60.
std::array<uint8_t, 3> helix_colour(double h) {
  const double t = std::clamp((h + 60.0) / 120.0, 0.0, 1.0);
  return {static_cast<uint8_t>(255 * t), static_cast<uint8_t>(255 * (1 - std::abs(2 * t - 1))),
          static_cast<uint8_t>(255 * (1 - t))};
}

/// The ventricles cut across the long axis at mid-height, the apex's half seen from the base
/// (anterior up): the cut's faces coloured by the helix angle of their tetrahedron's fibre
/// against the long axis, with the radial direction from the axis as the wall's normal; the
/// other faces grey.
Picture fibres_picture(const TetMesh& m, const std::vector<Vec3>& fibres, const Vec3& axis) {
  double lo = 1e300, hi = -1e300;
  Vec3 centre{};
  for (const Vec3& p : m.vertices) {
    lo = std::min(lo, dot(p, axis));
    hi = std::max(hi, dot(p, axis));
    centre += p / static_cast<double>(m.vertices.size());
  }
  const double cut = lo + 0.5 * (hi - lo);
  TetMesh kept;
  kept.vertices = m.vertices;
  std::vector<size_t> source;
  for (size_t t = 0; t < m.tets.size(); ++t) {
    Vec3 c{};
    for (int32_t v : m.tets[t]) c += m.vertices[static_cast<size_t>(v)] / 4.0;
    if (dot(c, axis) > cut) continue;
    kept.tets.push_back(m.tets[t]);
    source.push_back(t);
  }
  std::vector<int32_t> tet;
  const std::vector<std::array<int32_t, 3>> tris = boundary_faces(kept, &tet);
  std::vector<std::array<uint8_t, 3>> cols(tris.size(), {190, 190, 190});
  Vec3 box_lo{1e300, 1e300, 1e300}, box_hi{-1e300, -1e300, -1e300};
  for (size_t i = 0; i < tris.size(); ++i) {
    Vec3 c{};
    for (int32_t v : tris[i]) c += m.vertices[static_cast<size_t>(v)] / 3.0;
    if (dot(c, axis) < cut - 1.5) continue;  // not on the cut (within a lattice cell of it)
    for (int a = 0; a < 3; ++a) {
      box_lo[a] = std::min(box_lo[a], c[a]);
      box_hi[a] = std::max(box_hi[a], c[a]);
    }
    const Vec3 d = c - centre;
    const Vec3 radial = d - dot(d, axis) * axis;
    cols[i] = helix_colour(helix_angle_deg(fibres[source[static_cast<size_t>(tet[i])]], radial, axis));
  }
  const Vec3 forward = -axis;
  Vec3 up = Vec3{0, -1, 0} - dot(Vec3{0, -1, 0}, forward) * forward;  // patient anterior (LPS -y)
  up = norm(up) > 1e-6 ? normalized(up) : normalized(Vec3{0, 0, 1} - forward.z * forward);
  Picture img(440, 440, 255);
  render::draw_triangles(img, {cross(forward, up), up, forward, box_lo, box_hi}, m.vertices, tris, cols);
  return img;
}

void models_section(std::ostringstream& body, const ReportInputs& in, const Frame& frame) {
  const Vec3 &lo = frame.lo, &hi = frame.hi;
  const Vec3 centre = frame.centre();
  body << "</div><h2>Models (anterior view)</h2><div class=\"row\">";
  const auto grey = [](int) { return std::array<uint8_t, 3>{205, 205, 205}; };
  const auto kept = [](int) { return std::array<uint8_t, 3>{230, 200, 190}; };
  const auto red = [](int) { return std::array<uint8_t, 3>{220, 30, 30}; };
  const auto lab = [](int l) { return render::label_color(l); };
  const auto dim = [](int) { return std::array<uint8_t, 3>{150, 150, 150}; };
  if (in.initial && !in.initial->empty())
    body << img_tag(
        "initial_surface",
        surface_picture({in.initial}, {grey}, anterior(box_lo(in.initial->vertices), box_hi(in.initial->vertices))),
        "initial model: the isosurface");
  if (in.curated) {
    Vec3 l2 = lo, h2 = hi;
    widen_box(l2, h2, in.discarded);
    widen_box(l2, h2, in.cut_vessels);
    // Discarded parts first, the kept heart drawn over them (each mesh has its own depth buffer),
    // so ribs and sternum in front do not hide the heart.
    body << img_tag("curated_model",
                    surface_picture({in.discarded, in.cut_vessels, in.curated}, {red, dim, kept}, anterior(l2, h2)),
                    "curated model, discarded parts in red, vessels cut off in grey (kept heart drawn on top)");
  }
  if (in.compartments) {
    // The vessels cut off (veins, the aorta's branches) in grey behind the compartments, framed
    // with them: what the model leaves out is seen next to what it keeps.
    Vec3 l2 = lo, h2 = hi;
    widen_box(l2, h2, in.cut_vessels);
    const bool cut = in.cut_vessels && !in.cut_vessels->empty();
    body << img_tag("compartments", surface_picture({in.cut_vessels, in.compartments}, {dim, lab}, anterior(l2, h2)),
                    cut ? "six compartments, vessels cut off in grey" : "six compartments");
    body << img_tag("compartments_posterior",
                    surface_picture({in.cut_vessels, in.compartments}, {dim, lab}, posterior(l2, h2)),
                    cut ? "the same from behind, where the atria and the pulmonary veins lie"
                        : "the same from behind, where the atria lie");
  }
  if (in.outer)
    body << img_tag("muscle_wall", surface_picture({in.outer}, {lab}, anterior(lo, hi)),
                    "muscle wall (outer wall by nearest compartment)");
  if (in.wall && !in.wall->tets.empty()) {
    std::vector<std::array<int32_t, 3>> t1, t2;
    std::vector<std::array<uint8_t, 3>> c1, c2;
    cut_faces(
        *in.wall, [&](const Vec3& c) { return c.z < centre.z; }, t1, c1);
    cut_faces(
        *in.wall, [&](const Vec3& c) { return c.y > centre.y; }, t2, c2);
    Picture a(440, 440, 255), b(440, 440, 255);
    render::draw_triangles(a, {{1, 0, 0}, {0, -1, 0}, {0, 0, -1}, lo, hi}, in.wall->vertices, t1,
                           c1);  // from above, anterior up
    render::draw_triangles(b, anterior(lo, hi), in.wall->vertices, t2, c2);
    body << img_tag("mesh_cut_axial", a, "tetrahedral wall mesh cut at mid height, seen from above, coloured by label");
    body << img_tag("mesh_cut_coronal", b, "tetrahedral wall mesh cut at mid depth, seen from the front");
  }
  if (in.ventricles && in.fibres && !in.ventricles->tets.empty() && in.fibres->size() == in.ventricles->tets.size())
    body << img_tag("ventricles_fibres", fibres_picture(*in.ventricles, *in.fibres, in.long_axis),
                    "the ventricles cut across the long axis at mid-height, seen from the base (anterior up): "
                    "the fibres' helix angle, blue -60 degrees, green 0, red +60 (rule: +40 at the endocardium, "
                    "-50 at the epicardium; measured against the radial direction from the axis, so the RV's "
                    "wall reads roughly)");
}

/// The rho sweep (from the curation), dihedral angles, wall thickness and seconds per stage (from
/// the summary).
void plots_section(std::ostringstream& body, const ReportInputs& in) {
  const json& S = in.summary;
  body << "</div><h2>Plots</h2><div class=\"row\">";
  if (!in.clean_sweep.empty()) {
    std::vector<std::pair<double, double>> n, v;
    for (const RhoSample& r : in.clean_sweep) {
      n.push_back({r.rho, static_cast<double>(r.clusters)});
      v.push_back({r.rho, r.largest_ml});
    }
    body << svg_lines("plot_rho", "clusters (>= 1 % of volume) against rho", {{"clusters", n}},
                      {{"rho_clean", in.rho_clean}, {"rho_split", in.rho_split}}, "rho (log)", "clusters", true);
    body << svg_lines("plot_rho_volume", "largest cluster volume against rho", {{"largest cluster (mL)", v}},
                      {{"rho_clean", in.rho_clean}}, "rho (log)", "mL", true);
  }
  if (S.contains("mesh") && S["mesh"].contains("wall")) {
    std::vector<std::string> names;
    std::vector<double> vals;
    const auto& h = S["mesh"]["wall"]["dihedral_histogram_10deg"];
    for (size_t i = 0; i < h.size(); ++i) {
      names.push_back(i % 3 == 0 ? std::to_string(10 * i) : "");
      vals.push_back(h[i].get<double>());
    }
    body << svg_bars("plot_dihedral", "wall mesh dihedral angles (10 degree bins)", names, vals, {}, {}, "count");
  }
  if (S.contains("offset")) {
    std::vector<std::string> names;
    std::vector<double> vals, req;
    std::vector<std::pair<double, double>> wh;
    for (int l = kLV; l <= kPA; ++l) {
      const json& t = S["offset"]["thickness"][std::string(label_name(l))];
      names.push_back(std::string(label_name(l)));
      vals.push_back(t["mean_mm"].get<double>());
      wh.push_back({t["p5_mm"].get<double>(), t["p95_mm"].get<double>()});
      req.push_back(t["requested_mm"].get<double>());
    }
    body << svg_bars("plot_thickness", "wall thickness: measured mean, 5-95 %, requested (red)", names, vals, wh, req,
                     "mm");
  }
  if (S.contains("timings")) {
    std::vector<std::string> names;
    std::vector<double> vals;
    for (const auto& [k, v] : S["timings"].items())
      if (k != "total") {
        names.push_back(k);
        vals.push_back(v.get<double>());
      }
    body << svg_bars("plot_timing", "seconds per stage", names, vals, {}, {}, "s");
  }
}

/// The compartments' table, the warnings and the summary itself.
void summary_section(std::ostringstream& body, const json& S) {
  body << "</div><h2>Summary</h2><table><tr><th>compartment</th><th>volume (mL)</th><th>inner-wall area "
          "(cm²)</th><th>naming confidence</th></tr>";
  if (S.contains("segmentation")) {
    const bool replayed = S["segmentation"].value("naming", "automatic") == "recipe";
    for (const auto& [k, v] : S["segmentation"]["compartments"].items())
      body << "<tr><td>" << k << "</td><td>" << std::to_string(v["volume_ml"].get<double>()).substr(0, 6) << "</td><td>"
           << std::to_string(v["area_mm2"].get<double>() / 100).substr(0, 6) << "</td><td>"
           << (replayed ? std::string("from the recipe") : std::to_string(v["confidence"].get<double>()).substr(0, 4))
           << "</td></tr>";
    if (S["segmentation"].contains("cut_vessels_ml") && S["segmentation"]["cut_vessels_ml"].get<double>() > 0)
      body << "<tr><td>vessels cut off (veins, artery branches)</td><td>"
           << std::to_string(S["segmentation"]["cut_vessels_ml"].get<double>()).substr(0, 6)
           << "</td><td></td><td></td></tr>";
  }
  body << "</table>";
  if (S.contains("caps") && S["caps"].contains("count")) {
    body << "<h3>Inlets and outlets (the blood mesh's caps)</h3><table><tr><th>compartment</th><th>caps</th>"
            "<th>each: what it opens to, equivalent diameter (mm)</th></tr>";
    for (const auto& [where, n] : S["caps"]["count"].items()) {
      std::string d;
      for (const auto& cap : S["caps"]["caps"]) {
        const std::string key = cap["compartment"].get<std::string>() +
                                (cap["kind"].get<std::string>() == "scan border" ? " (scan border)" : "");
        if (key != where) continue;
        d += (d.empty() ? "" : "; ") + cap.value("anatomy", std::string()) + " " +
             std::to_string(std::lround(cap["equivalent_diameter_mm"].get<double>()));
      }
      body << "<tr><td>" << esc(where) << "</td><td>" << n.get<int>() << "</td><td>" << esc(d) << "</td></tr>";
    }
    body << "</table>";
  }
  if (S.contains("valves") && !S["valves"].empty()) {
    body << "<h3>Valve planes (the blood mesh's discs between compartments)</h3><table><tr><th>valve</th>"
            "<th>between</th><th>disc area (cm²)</th><th>equivalent diameter (mm)</th><th>adult range (mm)</th></tr>";
    for (const auto& [name, v] : S["valves"].items()) {
      body << "<tr><td>" << esc(name) << "</td><td>" << esc(v["between"].get<std::string>()) << "</td>";
      if (!v.contains("disc_area_mm2")) {
        body << "<td colspan=\"3\">not found (the compartments do not touch)</td></tr>";
        continue;
      }
      const auto& r = v["adult_range_mm"];
      body << "<td>" << std::to_string(v["disc_area_mm2"].get<double>() / 100).substr(0, 4) << "</td><td>"
           << std::lround(v["equivalent_diameter_mm"].get<double>())
           << (v["in_adult_range"].get<bool>() ? "" : " (outside)") << "</td><td>" << std::lround(r[0].get<double>())
           << "-" << std::lround(r[1].get<double>()) << "</td></tr>";
    }
    body << "</table>";
  }
  if (S.contains("plausibility")) {
    body << "<h3>What the model holds</h3><table><tr><th>compartment</th><th>status</th></tr>";
    for (const auto& [k, v] : S["plausibility"]["compartments"].items()) {
      std::string b;
      for (const auto& x : v["borders"]) {
        b += b.empty() ? " (" : ", ";
        b += x.get<std::string>();
      }
      body << "<tr><td>" << k << "</td><td>" << esc(v["status"].get<std::string>() + (b.empty() ? "" : b + " border)"))
           << "</td></tr>";
    }
    body << "</table>";
  }
  std::vector<std::string> warnings;
  for (const char* section : {"segmentation", "plausibility"})
    if (S.contains(section))
      for (const auto& w : S[section]["warnings"]) warnings.push_back(w.get<std::string>());
  if (!warnings.empty()) {
    body << "<p class=\"warn\">Warnings:</p><ul>";
    for (const auto& w : warnings) body << "<li>" << esc(w) << "</li>";
    body << "</ul>";
  }
  body << "<pre>" << esc(S.dump(1).substr(0, 6000)) << "</pre>";
}

}  // namespace

void write_report(const ReportInputs& in, const fs::path& html) {
  std::ostringstream body;
  if (in.compartments && !in.compartments->triangles.empty())
    body << view::view_section(in.view ? *in.view : view::compartments_view(*in.compartments),
                               {in.outer, in.cut_vessels, in.valves}, in.recipe);
  const Frame frame = heart_frame(in);
  slices_section(body, in, frame.centre());
  models_section(body, in, frame);
  plots_section(body, in);
  summary_section(body, in.summary);
  const std::string page =
      "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>heartmesh report</title><style>"
      "body{font-family:sans-serif;margin:20px;max-width:1450px}.row{display:flex;flex-wrap:wrap;gap:12px}"
      "figure{margin:0}figcaption{font-size:12px;color:#444;max-width:440px}img{max-width:440px;border:1px solid #ccc}"
      "table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:3px "
      "8px}.warn{color:#b00}pre{font-size:11px;background:#f4f4f4;padding:8px}"
      "</style></head><body><h1>heartmesh report</h1>\n" +
      body.str() + "</body></html>\n";
  write_atomically(html, [&](const fs::path& tmp) {
    std::ofstream os(tmp);
    os << page;
    if (!os) throw IoError("cannot write " + html.string());
  });
}

}  // namespace heartmesh
