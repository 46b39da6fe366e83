// heartmesh command-line tool: a thin layer over the library. Each subcommand parses its
// options, calls one library function, and prints one line per result. Errors print one line and
// exit non-zero (the exit code says which kind).
#include <CLI/CLI.hpp>

#include <unistd.h>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <limits>
#include <memory>
#include <sstream>
#include <vector>

#include "heartmesh/error.h"
#include "heartmesh/evaluate.h"
#include "heartmesh/labels.h"
#include "heartmesh/parallel.h"
#include "heartmesh/phantom.h"
#include "heartmesh/pipeline.h"
#include "heartmesh/plausibility.h"
#include "heartmesh/preprocess.h"
#include "heartmesh/segmentation_input.h"
#include "heartmesh/surface.h"
#include "heartmesh/volume.h"

namespace fs = std::filesystem;
using namespace heartmesh;

namespace {

/// Subcommands run after parsing completes, so global options (threads) apply first.
std::vector<std::pair<CLI::App*, std::function<void()>>>& commands() {
  static std::vector<std::pair<CLI::App*, std::function<void()>>> c;
  return c;
}
void on_run(CLI::App* sub, std::function<void()> f) { commands().emplace_back(sub, std::move(f)); }

void cmd_phantom(CLI::App& app) {
  auto* sub = app.add_subcommand("phantom", "write a synthetic cardiac CT and its truth label map");
  static std::string out, labels_out, size = "small", from_labels, hu_table;
  static PhantomParams p;
  static double blur = -1, noise = -1;
  sub->add_option("-o,--output", out, "CT output (.nii.gz, .nrrd, .mha, .rawiv)")->required();
  sub->add_option("--labels", labels_out, "truth label map output (.nii.gz, .nrrd)");
  sub->add_option("--size", size, "tiny | small | medium | seed (512x512x368)");
  sub->add_option("--blur", blur, "partial-volume blur sigma in mm");
  sub->add_option("--noise", noise, "noise sigma in HU");
  sub->add_option("--seed", p.seed, "noise seed");
  sub->add_option("--from-labels", from_labels, "make the CT from this label map instead")->check(CLI::ExistingPath);
  sub->add_option("--hu", hu_table, "label=HU table for --from-labels, e.g. 0=40,1=110,2=380 (default: MM-WHS table)");
  on_run(sub, [&] {
    if (!from_labels.empty()) {
      FromLabelsParams fp = mmwhs_ct_params();
      if (!hu_table.empty()) parse_hu_table(hu_table, fp);
      if (blur >= 0) fp.blur_mm = blur;
      if (noise >= 0) fp.noise_hu = noise;
      fp.seed = p.seed;
      const LabelMap lm = read_label_map(from_labels);
      write_ct_int16(ct_from_labels(lm, fp), out);
      std::printf("wrote %s (%lld x %lld x %lld)\n", out.c_str(), static_cast<long long>(lm.grid.size[0]),
                  static_cast<long long>(lm.grid.size[1]), static_cast<long long>(lm.grid.size[2]));
      return;
    }
    p.size = phantom_size(size);
    if (blur >= 0) p.blur_mm = blur;
    if (noise >= 0) p.noise_hu = noise;
    const Phantom ph = make_phantom(p);
    write_ct_int16(ph.ct, out);
    if (!labels_out.empty()) write_label_map(ph.labels, labels_out);
    std::printf("wrote %s (%lld x %lld x %lld, %.3f x %.3f x %.3f mm)\n", out.c_str(),
                static_cast<long long>(p.size[0]), static_cast<long long>(p.size[1]), static_cast<long long>(p.size[2]),
                ph.ct.grid.spacing.x, ph.ct.grid.spacing.y, ph.ct.grid.spacing.z);
  });
}

/// Reads a CT, printing read_volume's notes (defined below, beside the verbosity).
Volume read_ct(const std::string& path, std::vector<std::string>* notes = nullptr);

void cmd_extract(CLI::App& app) {
  auto* sub = app.add_subcommand("extract", "blood-pool isosurface (initial model) of a CT");
  static std::string in, out;
  static double iso = std::nan("");
  static bool largest = false;
  static double smooth = 0;
  sub->add_option("input", in, "CT volume or DICOM directory")->required();
  sub->add_option("-o,--output", out, "surface (.ply, .off, .stl, .obj, .vtp)")->required();
  sub->add_option("--isovalue", iso, "isovalue in HU (default: automatic from the histogram)");
  sub->add_option("--smooth", smooth, "Gaussian denoising sigma in mm before extraction");
  sub->add_flag("--largest", largest, "keep only the largest connected component");
  on_run(sub, [&] {
    Volume ct = read_ct(in);
    if (smooth > 0) ct = gaussian_smooth(ct, smooth);
    double isovalue = iso;
    if (std::isnan(isovalue)) {
      const IsovalueChoice c = auto_isovalue(ct);
      isovalue = c.isovalue;
      std::printf("isovalue %.1f HU (tissue peak %.0f HU, blood peak %.0f HU)\n", c.isovalue, c.tissue_mode,
                  c.blood_mode);
    }
    SurfaceMesh m = extract_surface(ct, isovalue);
    if (largest) {
      const auto comp = triangle_components(m);
      std::vector<char> keep(comp.size());
      for (size_t i = 0; i < comp.size(); ++i) keep[i] = comp[i] == 0;
      m = select_triangles(m, keep);
    }
    write_surface(m, out);
    std::printf("wrote %s: %zu vertices, %zu triangles, %.1f mL enclosed\n", out.c_str(), m.vertices.size(),
                m.triangles.size(), enclosed_volume(m) / 1000.0);
  });
}

/// Verbosity from -q / -v; progress goes to stderr, one line per stage when verbose or on a TTY.
int g_verbosity = 0;  // -1 quiet, 0 normal, 1 verbose

StageLog progress() {
  const bool tty = ::isatty(STDERR_FILENO);
  return [tty](const std::string& stage, double fraction, double seconds) {
    if (g_verbosity < 0 || (!tty && g_verbosity == 0)) return;
    if (fraction <= 0) {
      if (tty) std::fprintf(stderr, "  %-8s [%-20s] running", stage.c_str(), "");
    } else {
      std::fprintf(stderr, "%s  %-8s [%s] %7.2f s\n", tty ? "\r" : "", stage.c_str(), "====================", seconds);
    }
    std::fflush(stderr);
  };
}

/// The exit code main returns when every subcommand succeeded (kExitPartialOrImplausible when a
/// model was written but is partial or implausible).
int g_exit_code = 0;

/// Reads a CT; what reading changed (a resampled DICOM series) is printed as one note line each.
Volume read_ct(const std::string& path, std::vector<std::string>* notes) {
  std::vector<std::string> own;
  Volume v = read_volume(path, notes ? notes : &own);
  for (const std::string& line : notes ? *notes : own)
    if (g_verbosity >= 0) std::fprintf(stderr, "heartmesh: note: %s\n", line.c_str());
  return v;
}

/// One note line per note of a run (StageContext::note), one warning line per plausibility
/// finding (plausibility.h) and its exit code.
void report_notes_and_plausibility(const nlohmann::json& summary) {
  if (summary.contains("notes"))
    for (const auto& line : summary["notes"])
      if (g_verbosity >= 0) std::fprintf(stderr, "heartmesh: note: %s\n", line.get<std::string>().c_str());
  if (!summary.contains("plausibility")) return;
  const auto& w = summary["plausibility"]["warnings"];
  for (const auto& line : w)
    if (g_verbosity >= 0) std::fprintf(stderr, "heartmesh: warning: %s\n", line.get<std::string>().c_str());
  if (!w.empty()) g_exit_code = kExitPartialOrImplausible;
}

/// Options shared by the pipeline subcommands (run, curate, segment, offset, mesh).
struct RunOpts {
  std::string in, out, recipe, from, thickness, preset, segmentation, label_table = "totalsegmentator", formats;
  double iso = std::nan(""), rho_clean = std::nan(""), rho_split = std::nan(""), band = std::nan(""),
         lattice = std::nan("");
  int grid = 0, grading = -1;
  int64_t surface_triangles = -1;
  int order = 0;
  bool hex = false;
  bool totalseg = false, combined = false, blood_mesh_complete = false, surfaces = false;
};

void parse_thickness(const std::string& text, OffsetParams& p) {
  std::istringstream is(text);
  std::string item;
  while (std::getline(is, item, ',')) {
    const auto eq = item.find('=');
    const int16_t l = eq == std::string::npos ? int16_t(0) : compartment_from_name(item.substr(0, eq));
    if (l > 0) p.thickness_mm[static_cast<size_t>(l)] = std::stod(item.substr(eq + 1));
    if (l == 0) throw InvalidParameter("bad thickness entry '" + item + "' (expected e.g. LV=10,RV=4)");
  }
}

void cmd_run(CLI::App& app, const char* name, const std::string& until, const char* what) {
  auto* sub = app.add_subcommand(name, what);
  static std::vector<std::unique_ptr<RunOpts>> all;
  all.push_back(std::make_unique<RunOpts>());
  RunOpts& o = *all.back();
  sub->add_option("input", o.in, "CT volume or DICOM directory (optional with --segmentation)");
  sub->add_option("-o,--output", o.out, "output directory")->required();
  sub->add_option("--segmentation", o.segmentation,
                  "a label map of the compartments made elsewhere: wall, meshes and report from it (no flow, "
                  "curation or segmentation; with a CT on its grid, the report shows the CT)");
  sub->add_option("--label-table", o.label_table,
                  "the segmentation's numbering: totalsegmentator (default), mmwhs, heartmesh or a JSON file "
                  "{\"<value>\": \"LV\", ...}");
  sub->add_option("--recipe", o.recipe, "replay or override with this recipe (JSON)");
  sub->add_option(
      "--from", o.from,
      "start at this stage, reusing the earlier stages' files in the output directory (offset, mesh, report)");
  sub->add_option("--isovalue", o.iso, "blood-pool isovalue in HU");
  sub->add_option("--rho-clean", o.rho_clean, "merge ratio for curation");
  sub->add_option("--rho-split", o.rho_split, "merge ratio for the left/right split");
  sub->add_option("--thickness", o.thickness, "wall thickness in mm per compartment, e.g. LV=10,RV=4,LA=2");
  sub->add_option("--offset-preset", o.preset, "offset parameter set: anatomical (default) or seed");
  sub->add_option("--band", o.band, "smoothing band width in mm (0 = none)");
  sub->add_option("--grid", o.grid, "distance grid cells along the longest side (default 257)");
  sub->add_option("--lattice", o.lattice, "tetrahedral lattice spacing in mm");
  sub->add_option("--grading", o.grading,
                  "graded lattice levels: cells up to 2^N lattice spacings inside (default 4; 0 = uniform)");
  sub->add_flag("--surfaces", o.surfaces,
                "also write smooth, decimated closed surfaces of the compartments, the blood pool and the outer wall "
                "(surfaces/: .ply, .vtp, .stl by --formats), within half a voxel of the smoothed isosurface");
  sub->add_option("--surface-triangles", o.surface_triangles,
                  "with --surfaces (implied): at most this many triangles per surface (0 = the fewest within half "
                  "a voxel, the default)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option(
         "--order", o.order,
         "2: also write the wall as 10-node tetrahedra whose boundary edges follow its surfaces (wall_order2.*)")
      ->check(CLI::Range(1, 2));
  sub->add_flag("--hex", o.hex, "also write the wall as hexahedra, four per tetrahedron (wall_hex.*)");
  sub->add_flag("--combined", o.combined, "also write blood and wall in one conforming mesh (heart.*)");
  sub->add_option("--formats", o.formats,
                  "file formats, comma-separated: vtu, vtp, msh (Gmsh binary), mesh (Medit), carp (openCARP), "
                  "svmp (svMultiPhysics mesh-complete), stl, nrrd, rawiv; all; default (vtu,vtp). The JSON, "
                  "NIfTI, PLY files, .vtu meshes and report are always written");
  sub->add_flag("--blood-mesh-complete", o.blood_mesh_complete,
                "also write the blood mesh as an svMultiPhysics mesh-complete folder (walls and caps as faces)");
  sub->add_flag("--totalsegmentator-labels", o.totalseg, "also write the label map in TotalSegmentator numbering");
  on_run(sub, [&o, until] {
    RunOptions ro;
    ro.until = until;
    ro.log = progress();
    if (!o.from.empty()) ro.from = o.from;
    Recipe r;
    if (!o.recipe.empty())
      r = Recipe::load(o.recipe);
    else if (ro.from != "surface" && fs::exists(fs::path(o.out) / "recipe.json"))
      r = Recipe::load(fs::path(o.out) / "recipe.json");
    if (!std::isnan(o.iso)) r.surface.isovalue = o.iso;
    if (!std::isnan(o.rho_clean)) r.curate.rho_clean = o.rho_clean;
    if (!std::isnan(o.rho_split)) r.curate.rho_split = o.rho_split;
    if (!o.preset.empty()) r.offset = offset_preset(o.preset);
    if (!o.thickness.empty()) parse_thickness(o.thickness, r.offset);
    if (!std::isnan(o.band)) r.offset.band_mm = o.band;
    if (o.grid > 0) r.offset.grid_size = o.grid;
    if (!std::isnan(o.lattice)) r.mesh.lattice_mm = o.lattice;
    if (o.grading == 0) r.mesh.graded = false;
    if (o.grading > 0) {
      r.mesh.graded = true;
      r.mesh.grading_levels = o.grading;
    }
    if (o.totalseg) r.segment.totalsegmentator_labels = true;
    if (o.combined) r.mesh.combined_mesh = true;
    if (o.order > 0) r.mesh.order = o.order;
    if (o.hex) r.mesh.hex = true;
    if (o.surfaces || o.surface_triangles >= 0) r.surfaces.enabled = true;
    if (o.surface_triangles >= 0) r.surfaces.triangles = o.surface_triangles;
    if (o.blood_mesh_complete) r.mesh.blood_mesh_complete = true;
    if (!o.formats.empty()) r.output.formats = OutputParams::parse(o.formats);
    if (o.in.empty() && o.segmentation.empty()) throw InvalidParameter("give a CT (input) or --segmentation");
    const auto t0 = std::chrono::steady_clock::now();
    std::optional<SegmentationInput> seg;
    if (!o.segmentation.empty()) {
      const SegmentationTable table = segmentation_table(o.label_table);
      seg = renumber_segmentation(read_label_map(o.segmentation), table, o.segmentation);
    }
    const Volume ct = o.in.empty() ? Volume{} : read_ct(o.in, &ro.input_notes);
    ro.log("read", 1.0, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    const PipelineResult res = seg ? run_pipeline_on_segmentation(*seg, o.in.empty() ? nullptr : &ct, r, o.out, ro)
                                   : run_pipeline(ct, r, o.out, ro);
    if (g_verbosity >= 0)
      std::printf("wrote %s%s\n", o.out.c_str(), until == "report" ? " (report.html, summary.json, recipe.json)" : "");
    report_notes_and_plausibility(res.summary);
  });
}

void cmd_demo(CLI::App& app) {
  auto* sub = app.add_subcommand("demo", "make a phantom CT and run the whole pipeline on it");
  static std::string out = "out/demo", size = "small";
  sub->add_option("-o,--output", out, "output directory");
  sub->add_option("--size", size, "phantom size: tiny | small | medium | seed");
  on_run(sub, [&] {
    PhantomParams p;
    p.size = phantom_size(size);
    const Phantom ph = make_phantom(p);
    fs::create_directories(out);
    write_ct_int16(ph.ct, fs::path(out) / "phantom_ct.nii.gz");
    write_label_map(ph.labels, fs::path(out) / "phantom_truth.nii.gz");
    RunOptions ro;
    ro.log = progress();
    report_notes_and_plausibility(run_pipeline(ph.ct, Recipe{}, out, ro).summary);
    if (g_verbosity >= 0) std::printf("report: %s\n", fs::absolute(fs::path(out) / "report.html").c_str());
  });
}

void cmd_evaluate(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "evaluate", "agreement of a model's compartments with reference segmentations (Dice, share inside, absent)");
  static std::string model, map = "heartmesh", ct_path, json_out;
  static std::vector<std::string> refs;
  static double min_hu = std::nan("");
  sub->add_option("model", model, "output directory of a run (its labels.nii.gz) or a label map")->required();
  sub->add_option("references", refs, "reference label maps, or COMPARTMENT=MASK for one compartment's mask")
      ->required();
  sub->add_option("--map", map, "reference numbering: heartmesh | mmwhs | totalsegmentator | e.g. 500=LV,600=RV");
  sub->add_option("--ct", ct_path, "the CT, for --min-hu");
  sub->add_option("--min-hu", min_hu, "count only reference voxels at least this bright in the CT");
  sub->add_option("--json", json_out, "also write the figures as JSON");
  on_run(sub, [&] {
    const fs::path labels_path = fs::is_directory(model) ? fs::path(model) / "labels.nii.gz" : fs::path(model);
    if (!fs::exists(labels_path)) throw IoError("file not found: " + labels_path.string());
    const LabelMap ours = read_label_map(labels_path);
    if (!std::isnan(min_hu) && ct_path.empty()) throw InvalidParameter("--min-hu needs --ct");
    Volume ct;
    EvaluateOptions eo;
    if (!ct_path.empty()) {
      ct = read_ct(ct_path);
      eo.ct = &ct;
      eo.min_hu = std::isnan(min_hu) ? -std::numeric_limits<double>::infinity() : min_hu;
    }
    const ReferenceMapping mapping = reference_mapping(map);
    Evaluation ev;
    for (const std::string& r : refs) {
      const auto eq = r.find('=');
      if (eq != std::string::npos && eq <= 2 && !fs::exists(r)) {
        const int16_t l = compartment_from_name(r.substr(0, eq));
        if (l == 0) throw InvalidParameter("unknown compartment in '" + r + "' (LV, RV, LA, RA, AO, PA)");
        evaluate_mask(ours, read_label_map(r.substr(eq + 1)), l, eo, ev);
      } else {
        evaluate_against(ours, read_label_map(r), mapping, eo, ev);
      }
    }
    for (int l = kLV; l <= kPA; ++l) {
      const auto& a = ev.compartments[static_cast<size_t>(l)];
      const std::string name(label_name(l));
      if (!a.in_reference && a.ours == 0) continue;
      if (!a.in_reference)
        std::printf("%s  not in the reference (ours %lld voxels)\n", name.c_str(), static_cast<long long>(a.ours));
      else
        std::printf("%s  dice %.3f  inside %.3f  (ours %lld, reference %lld voxels)\n", name.c_str(), a.dice(),
                    a.inside(), static_cast<long long>(a.ours), static_cast<long long>(a.reference));
    }
    std::string mis;
    for (int16_t l : ev.misnamed()) mis += (mis.empty() ? "" : " ") + std::string(label_name(l));
    std::printf("misnamed: %s\n", mis.empty() ? "none" : mis.c_str());
    if (!json_out.empty()) {
      std::ofstream os(json_out);
      os << ev.to_json().dump(2) << "\n";
      if (!os) throw IoError("cannot write " + json_out);
    }
  });
}

}  // namespace

int cli_main(int argc, char** argv) {
  // Freed memory is kept for reuse and large arrays are advised onto huge pages: huge_pages.cpp.
  CLI::App app{"heartmesh: cardiac CT to a labelled, simulation-ready heart model"};
  app.require_subcommand(1);
  app.fallthrough();  // global options (--threads, -q, -v) may follow the subcommand
  int threads = 0;
  app.add_option("--threads", threads, "worker threads (0 = all cores); results do not depend on it");
  bool quiet = false, verbose = false;
  app.add_flag("-q,--quiet", quiet, "print nothing but errors");
  app.add_flag("-v,--verbose", verbose, "print a line per stage even when not on a terminal");
  cmd_phantom(app);
  cmd_extract(app);
  cmd_run(app, "run", "report", "CT to heart model: every stage, every output, report.html");
  cmd_run(app, "curate", "curate", "CT to curated heart: surface, flow, clusters, left/right parts, clutter discarded");
  cmd_run(app, "segment", "segment",
          "CT to six compartments (LV RV LA RA AO PA), vessels cut off: surfaces, label maps, recipe");
  cmd_run(app, "offset", "offset", "CT to the muscle wall: generalized distance volume, outer wall, thickness");
  cmd_run(app, "mesh", "mesh", "CT to labelled tetrahedral meshes of the wall and the blood (.vtu .msh .mesh .elem)");
  cmd_demo(app);
  cmd_evaluate(app);
  try {
    app.parse(argc, argv);
    set_thread_count(threads);
    g_verbosity = quiet ? -1 : (verbose ? 1 : 0);
    for (auto& [sub, run] : commands())
      if (sub->parsed()) run();
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const heartmesh::Error& e) {
    std::fprintf(stderr, "heartmesh: error: %s\n", e.what());
    return e.exit_code();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "heartmesh: internal error: %s\n", e.what());
    return 1;
  }
  return g_exit_code;
}

int main(int argc, char** argv) {
  // A file-size limit (or a full quota) then fails the write with EFBIG, which the writers report
  // as one error line, instead of killing the process with a half-written file.
  std::signal(SIGXFSZ, SIG_IGN);
  try {
    return cli_main(argc, argv);
  } catch (...) {  // setting up the command line failed before any input was read
    std::fputs("heartmesh: internal error\n", stderr);
    return 1;
  }
}
