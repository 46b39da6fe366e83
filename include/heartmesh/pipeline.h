// The whole pipeline, written once: CT -> surface -> flow -> curation, with every parameter and
// decision recorded in a recipe (JSON) that replays the run.
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "heartmesh/curate.h"
#include "heartmesh/flow.h"
#include "heartmesh/segment.h"
#include "heartmesh/surface.h"
#include "heartmesh/volume.h"

namespace heartmesh {

/// Every parameter of every stage; unset optionals are chosen automatically and the chosen value
/// is written back into the recipe of the run.
struct Recipe {
  double smooth_mm = -1;             ///< Gaussian denoising sigma (mm); < 0: half the largest spacing
  std::optional<double> isovalue;    ///< HU; unset: auto_isovalue()
  std::optional<double> rho_clean;   ///< unset: plateau rule (curate.h)
  std::optional<double> rho_split;   ///< unset: last two-part split
  int keep_clusters = 1;
  /// Segmentation: every kept atom's compartment, keyed by its maximum's centre (mm). Unset:
  /// automatic (segment.h). Editing moves atoms between compartments.
  std::optional<std::vector<PieceAssignment>> assignments;
  bool totalsegmentator_labels = false;  ///< also write the label map in TotalSegmentator numbering

  nlohmann::json to_json() const;
  /// Throws InvalidInput on unknown keys or values of the wrong type.
  static Recipe from_json(const nlohmann::json& j);
  static Recipe load(const std::filesystem::path& p);
};

/// Stages in order; run_pipeline stops after `until`.
enum class Stage { Surface, Flow, Curate, Segment };

struct PipelineResult {
  Recipe recipe;  ///< with every automatic choice filled in
  nlohmann::json summary;
};

/// Progress callback: stage name and seconds it took.
using StageLog = std::function<void(const std::string& stage, double seconds)>;

/// Runs the stages on a CT and writes their outputs into out_dir (created; outputs are written
/// under temporary names and renamed, and "summary.json" is written last, so a directory without
/// it is not a finished run).
PipelineResult run_pipeline(const Volume& ct, const Recipe& recipe, const std::filesystem::path& out_dir,
                            Stage until = Stage::Segment, const StageLog& log = {});

}  // namespace heartmesh
