// report.html: a self-contained page: an interactive 3-D view of the model (WebGL, three.js
// inlined; src/render/view.h), then the seed's Figures 1 and 9 for this scan as pictures rendered
// in software (PNG data) and plots (inline SVG) for printing. Opens offline.
#pragma once

#include <filesystem>

#include <nlohmann/json.hpp>

#include "heartmesh/curate.h"
#include "heartmesh/offset.h"
#include "heartmesh/stuff.h"
#include "heartmesh/surface.h"
#include "heartmesh/volume.h"

namespace heartmesh {

struct ReportInputs {
  const Volume* ct = nullptr;
  const LabelMap* labels = nullptr;          ///< compartments on the CT grid
  const DistanceVolume* distance = nullptr;  ///< for the outer-wall contour on the slices
  const SurfaceMesh* initial = nullptr;      ///< initial isosurface
  const SurfaceMesh* curated = nullptr;      ///< kept heart (labels 1 left, 2 right)
  const SurfaceMesh* discarded = nullptr;
  const SurfaceMesh* compartments = nullptr;  ///< labelled by compartment
  const SurfaceMesh* cut_vessels = nullptr;   ///< kept by curation, in no compartment (veins, aortic branches)
  const SurfaceMesh* outer = nullptr;         ///< outer wall
  const SurfaceMesh* valves = nullptr;        ///< the valve planes, label = tag (31-34; the 3-D view)
  const TetMesh* wall = nullptr;              ///< muscle-wall tetrahedra, labelled
  const TetMesh* ventricles = nullptr;        ///< the ventricles' mesh (fibres.h)
  const std::vector<Vec3>* fibres = nullptr;  ///< its fibre per tetrahedron
  Vec3 long_axis{};                           ///< unit, apex to base
  /// Curation's rho sweep and the two rhos it chose (plotted); no plot when the sweep is empty.
  std::vector<RhoSample> clean_sweep;
  double rho_clean = 0, rho_split = 0;
  nlohmann::json summary;  ///< the run's summary (timings, quality, thickness)
  /// The 3-D view's blood pool (src/render/view.h blood_view); null: the compartments by label.
  const nlohmann::json* view = nullptr;
  nlohmann::json recipe;  ///< the run's recipe, which the view edits
};

/// The picture names the report promises (each appears as an <img> with this id).
const std::vector<std::string>& report_pictures();

/// Writes the report (temporary name + rename). Missing inputs leave their panel out.
void write_report(const ReportInputs& in, const std::filesystem::path& html);

}  // namespace heartmesh
