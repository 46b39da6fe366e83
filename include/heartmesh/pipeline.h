// The whole pipeline, written once: CT -> surface -> flow -> curation -> segmentation -> offset
// -> meshes -> report, with every parameter and decision recorded in a recipe (JSON) that
// replays the run. The CLI's subcommands all call run_pipeline with a last stage.
#pragma once

#include <array>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "heartmesh/curate.h"
#include "heartmesh/enhancement.h"
#include "heartmesh/fibres.h"
#include "heartmesh/offset.h"
#include "heartmesh/segment.h"
#include "heartmesh/segmentation_input.h"
#include "heartmesh/smooth_surface.h"
#include "heartmesh/stuff.h"
#include "heartmesh/surface.h"
#include "heartmesh/volume.h"

namespace heartmesh {

/// The recipe's "segment" section: the segmentation's parameters and the label maps written.
struct SegmentStageParams {
  /// Every kept atom's compartment, keyed by its maximum's centre (mm). Unset: automatic
  /// (segment.h). Editing moves atoms between compartments.
  std::optional<std::vector<PieceAssignment>> assignments;
  bool whole_heart = false;              ///< segment.h SegmentParams::whole_heart
  bool totalsegmentator_labels = false;  ///< also write the label map in TotalSegmentator numbering
  /// The heart sides the contrast enhanced (enhancement.h): with one, every kept atom is of that
  /// side and the other side's compartments are "not enhanced". Unset: both, or one where the
  /// two-sided model fails its check and a side not enhanced lies beside the heart.
  std::optional<EnhancedSides> enhanced;

  nlohmann::json to_json() const;
  static SegmentStageParams from_json(const nlohmann::json& j);
};

/// The recipe's "mesh" section: the tetrahedral meshes (stuff.h) and which are written.
struct MeshStageParams {
  double lattice_mm = 1.0;                             ///< BCC lattice spacing of the tetrahedral meshes
  double alpha_long = 0.24999, alpha_short = 0.41189;  ///< isosurface stuffing warping thresholds
  bool blood_mesh = true;                              ///< also mesh the blood volume {g <= 0}
  /// Graded lattice (stuff.h): lattice_mm at the surfaces, coarser by factors of two inside,
  /// up to 2^grading_levels lattice_mm. The surfaces, angles and volumes are those of the
  /// uniform lattice; the blood interior needs no more resolution than its surface.
  bool graded = true;
  int grading_levels = 4;
  /// Also mesh blood and wall in one conforming mesh (heart.*; stuff.h stuff_regions).
  bool combined_mesh = false;
  /// Also write the blood mesh as an svMultiPhysics mesh-complete folder for flow
  /// (blood-mesh-complete/: each compartment's wall and each cap a face). Off by default: on the
  /// real CT it adds 72 MB.
  bool blood_mesh_complete = false;
  /// 2: also write the wall as 10-node tetrahedra whose boundary edges follow the endocardium and
  /// epicardium (wall_order2.*; mesh_elements.h).
  int order = 1;
  /// Also write the wall as hexahedra, four per tetrahedron (wall_hex.*; mesh_elements.h).
  bool hex = false;

  StuffParams stuff() const;
  nlohmann::json to_json() const;
  static MeshStageParams from_json(const nlohmann::json& j);
};

/// The recipe's "fibres" section: the ventricles' model (fibres.h) and its rules.
struct FibreStageParams {
  bool ventricles = true;  ///< make the ventricles' model (ventricles.*)
  FibreRules rules;

  nlohmann::json to_json() const;
  static FibreStageParams from_json(const nlohmann::json& j);
};

/// The recipe's "output" section: the file formats a run writes (docs/DESIGN.md "Output formats").
/// Whatever the list, a run writes its JSON files, report.html, the NIfTI volumes, the PLY
/// surfaces and each tetrahedral mesh's compressed .vtu: what the report, a later stage and a
/// resumed run read back. The list adds
///   vtp    the labelled surfaces as compressed VTK PolyData (ParaView; in the default list)
///   msh    Gmsh 4.1 binary (Gmsh, FEniCS/dolfinx)
///   mesh   Medit, ASCII (MMG, CGAL, TetGen)
///   carp   openCARP, ASCII: .pts/.elem, the ventricles' .lon fibres and .surf/.vtx surfaces
///   svmp   the ventricles' svMultiPhysics mesh-complete folder (compressed VTK)
///   stl    the wall's boundary as binary STL (3-D printing)
///   nrrd, rawiv   the distance volume also in these formats (3D Slicer; the seed's tools)
/// A format not listed leaves no file of it from an earlier run in the output directory.
struct OutputParams {
  static constexpr std::array<const char*, 9> kFormats = {"vtu",  "vtp", "msh",  "mesh", "carp",
                                                          "svmp", "stl", "nrrd", "rawiv"};
  std::vector<std::string> formats = {"vtu", "vtp"};  ///< in kFormats' order, vtu first

  bool has(const std::string& format) const;
  /// A comma-separated list ("vtu,msh", "all", "default"; vtu is added where absent) in
  /// kFormats' order. InvalidParameter naming a format that is not one of kFormats.
  static std::vector<std::string> parse(const std::string& list);
  nlohmann::json to_json() const;
  static OutputParams from_json(const nlohmann::json& j);
};

/// Every parameter of every stage, one section per stage that has parameters. Unset optionals
/// are chosen automatically and the chosen value is written back into the recipe of the run.
struct Recipe {
  SurfaceParams surface;
  CurateParams curate;
  SegmentStageParams segment;
  OffsetParams offset;
  MeshStageParams mesh;
  FibreStageParams fibres;
  SmoothSurfaceParams surfaces;
  OutputParams output;

  /// {"surface": ..., "curate": ..., "segment": ..., "offset": ..., "mesh": ..., "fibres": ...,
  /// "surfaces": ..., "output": ...}
  nlohmann::json to_json() const;
  /// Throws InvalidInput on unknown keys or values of the wrong type (each section checks its own).
  static Recipe from_json(const nlohmann::json& j);
  static Recipe load(const std::filesystem::path& p);
  /// Checks the values every stage will use, before any stage runs (run_pipeline calls it), so a
  /// wrong one leaves no stage's files: InvalidParameter naming the first. Beyond what each stage
  /// checks itself: a lattice of 0.1-20 mm, walls of at most 50 mm.
  void validate() const;
};

/// The stages in order: surface, flow, curate, segment, offset, mesh, fibres, surfaces, report.
std::vector<std::string> stage_names();

struct PipelineResult {
  Recipe recipe;  ///< with every automatic choice filled in
  nlohmann::json summary;
};

/// Progress: called with fraction 0 when a stage starts and 1 (with its seconds) when it ends.
using StageLog = std::function<void(const std::string& stage, double fraction, double seconds)>;

struct RunOptions {
  /// The first stage run. A later stage than "surface" reads the earlier stages' results back from
  /// the files of an earlier run in the output directory: possible for "offset", "mesh" and
  /// "report" (docs/DESIGN.md); the others are refused (InvalidInput).
  std::string from = "surface";
  std::string until = "report";  ///< the last stage run
  StageLog log;
  /// What reading the CT changed (read_volume's notes), kept as summary.json's input.notes.
  std::vector<std::string> input_notes;
};

/// Runs the stages on a CT and writes their outputs into out_dir. Outputs are written under
/// temporary names and renamed; summary.json and report.html are removed at the start and
/// written last, so a directory without them is not a finished run. Throws InvalidParameter for
/// an unknown stage name.
PipelineResult run_pipeline(const Volume& ct, const Recipe& recipe, const std::filesystem::path& out_dir,
                            const RunOptions& options);
/// A segmentation made elsewhere (segmentation_input.h) to wall, meshes and report: the stage
/// "labels" (its blood pool as the flow complex's tetrahedra, each named by the label map) takes
/// the place of surface, flow, curate and segment; then offset, mesh, fibres and report as on a
/// CT. `ct`, where given, must lie on the segmentation's grid (InvalidInput otherwise) and is what
/// the report's slices show; without it they show the segmentation (blood 300, myocardium 100,
/// the rest -100 HU). options.from "surface" (the default) means "labels".
PipelineResult run_pipeline_on_segmentation(const SegmentationInput& seg, const Volume* ct, const Recipe& recipe,
                                            const std::filesystem::path& out_dir, const RunOptions& options);
/// All stages from the start up to `until`.
PipelineResult run_pipeline(const Volume& ct, const Recipe& recipe, const std::filesystem::path& out_dir,
                            const std::string& until = "report", const StageLog& log = {});

}  // namespace heartmesh
