// The pipeline as a table of stages. Each stage reads the Model the earlier stages filled,
// computes, writes its files into the output directory and its sections of the summary, and
// fills its own part of the Model. A stage whose results the later stages need can read them
// back from its files (load), so that a run may start at a later stage; one that cannot says why.
// run_stages() is the one loop over the table; the built-in table is builtin_stages().
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "heartmesh/curate.h"
#include "heartmesh/flow.h"
#include "heartmesh/offset.h"
#include "heartmesh/pipeline.h"
#include "heartmesh/segment.h"
#include "heartmesh/segmentation_input.h"
#include "heartmesh/stuff.h"
#include "heartmesh/surface.h"
#include "heartmesh/volume.h"

namespace heartmesh::pipeline {

/// The in-memory results of a run, filled stage by stage (or read back from the files of an
/// earlier run for the stages before the first one run).
struct Model {
  const Volume* input = nullptr;  ///< the CT as read (the report's slices)
  // surface
  Volume ct;  ///< the CT as smoothed for extraction (segmentation reads its walls)
  /// The smoothed CT's histogram levels (auto_isovalue), also where the recipe gives the isovalue;
  /// unset where the histogram has no contrast peak. Curation's bone bound and the dim-side search
  /// read them.
  std::optional<IsovalueChoice> levels;
  SurfaceMesh initial;  ///< the isosurface at the blood-pool isovalue
  // flow
  std::vector<SurfaceComponent> components;  ///< the initial surface's connected components
  std::vector<int32_t> component_of;         ///< per initial triangle
  std::vector<char> chosen;                  ///< per component: triangulated
  FlowComplex flow;
  FlowTimings flow_timings;
  // curate
  Curation curation;
  SurfaceMesh discarded;  ///< discarded in-manifolds and the untriangulated components
  // segment
  Segmentation segmentation;
  std::vector<int16_t> tet_label;  ///< compartment per flow tetrahedron (segmentation.label_of_tet)
  LabelMap labels;                 ///< compartments on the CT grid
  LabelMap cut_labels;             ///< the vessels kept but cut off the compartments (1), CT grid
  SurfaceMesh curated;             ///< the compartments' union: the model's blood pool
  SurfaceMesh cut_vessels;         ///< kept by curation, in no compartment
  SurfaceMesh compartments;        ///< every compartment's surface, labelled
  SurfaceMesh inner;               ///< the blood pool's inner wall (the offset's input)
  nlohmann::json view;             ///< the 3-D view's blood pool (render/view.h blood_view); null: none
  // offset
  DistanceVolume distance;
  SurfaceMesh outer;
  // mesh
  TetMesh wall;
  SurfaceMesh valves;  ///< the valve planes' triangles, label = tag (31-34); empty without a blood mesh
  // fibres: the ventricles' mesh, its fibres (per tetrahedron) and long axis; empty when not made
  TetMesh ventricles;
  std::vector<Vec3> fibres;
  Vec3 long_axis{};
};

/// What a stage is given besides the Model.
struct StageContext {
  const Volume& input;
  Recipe& recipe;           ///< automatic choices are written back into it
  nlohmann::json& summary;  ///< the run's summary.json, section by section
  std::filesystem::path out;
  std::filesystem::path file(const char* name) const { return out / name; }
  /// A line for the user about something the run did not use as expected but went on without
  /// (summary.json "notes"; the CLI prints each as "heartmesh: note: ...").
  void note(const std::string& line);
  /// Whether the recipe's output lists `format` (OutputParams); where it does not, the file (or
  /// folder) `name` of an earlier run is removed, so that no stale file of it remains.
  bool wants(const char* format, const std::string& name) const;
  /// Writes to run beside the next stage (independent files): they may read only what no later
  /// stage modifies. The loop runs them concurrently with the next stage's run, or at the end.
  std::vector<std::function<void()>> deferred;
  void defer(std::function<void()> write) { deferred.push_back(std::move(write)); }
};

struct StageDef {
  std::string name;
  /// The summary.json sections it writes (a run that starts before it drops them).
  std::vector<std::string> sections;
  /// Computes the stage from the Model, writes its files and summary sections, fills the Model.
  /// A stage may write while it computes (independent files, each written whole then renamed).
  std::function<void(Model&, StageContext&)> run;
  /// Reads back from the output directory what later stages take from this stage. Called for the
  /// stages before the first one run.
  std::function<void(Model&, StageContext&)> load;
  /// Frees the Model's parts that no later stage reads (called after the stage's run); a new stage
  /// that reads them must come before this one.
  std::function<void(Model&)> release;
  /// Files that load() reads (checked before anything is loaded).
  std::vector<std::string> kept;
  /// Empty when a run may start at this stage (every earlier stage's load gives what it reads);
  /// otherwise why it cannot, for the one-line refusal.
  std::string not_resumable;
};

/// The built-in stages in order: surface, flow, curate, segment, offset, mesh, report.
const std::vector<StageDef>& builtin_stages();
/// The stage that takes a segmentation given as input in place of the first four (labels.cpp);
/// it keeps a reference to `seg`.
StageDef labels_stage(const SegmentationInput& seg);

/// The loop: loads the stages before options.from, runs options.from through options.until.
/// Throws InvalidParameter for an unknown stage name and InvalidInput when the run cannot start
/// at options.from (the stage cannot be resumed, or the output directory lacks its inputs).
PipelineResult run_stages(const std::vector<StageDef>& stages, const Volume& ct, const Recipe& recipe,
                          const std::filesystem::path& out_dir, const RunOptions& options);

/// Writes j (indented by 2, newline-terminated) under a temporary name and renames it.
void write_json(const nlohmann::json& j, const std::filesystem::path& p);

}  // namespace heartmesh::pipeline
