// The report's interactive 3-D view (docs/report.md, "The 3-D view"): its data and its HTML.
//
// The data are reduced surfaces with a value per face (the atom of a compartment face, the
// maximum of a curation face) and what the page needs to recolour and edit them: the kept atoms'
// keys and compartments (the recipe's segment.assignments), curation's saddle hierarchy (the merge
// rule replayed in the page for any rho). The page (web/src/view.js, bundled with three.js at
// build time) is inlined with its data, so the report stays one file that opens offline.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "heartmesh/curate.h"
#include "heartmesh/flow.h"
#include "heartmesh/segment.h"
#include "heartmesh/surface.h"

namespace heartmesh::view {

/// Triangles each surface of the view keeps at most (vertex_clustering's budget): six surfaces
/// of at most this many faces keep the report under 30 MB whatever the scan.
inline constexpr int64_t kViewTriangles = 200000;

/// A surface reduced for the view: positions (x, y, z per vertex, mm), triangles and one value
/// per triangle.
struct ViewMesh {
  std::vector<float> positions;
  std::vector<uint32_t> triangles;
  std::vector<int32_t> value;
};

/// Vertex clustering (Rossignac and Borrel): the vertices in each cube of a grid share one
/// position, their mean; triangles whose corners fall into fewer than three cubes go. The cube is
/// chosen from the surface's area so that at most `budget` triangles stay (a surface with fewer
/// is kept whole). `value` holds one value per triangle of `s` (empty: its labels, or 0).
ViewMesh vertex_clustering(const SurfaceMesh& s, const std::vector<int32_t>& value, int64_t budget = kViewTriangles);

/// The view's data of a mesh: {"positions", "triangles", "values"} as base64 of little-endian
/// float32, uint32 and int32 arrays.
nlohmann::json mesh_json(const ViewMesh& m);

/// The blood pool's part of the view, from the flow complex: the compartments' surface with each
/// face's atom (an index into seg.assignments) and compartment, the atoms (key, compartment,
/// volume), and the surface of every in-manifold curation swept with each face's maximum (an
/// index into the swept maxima), their h and volumes and the saddles between them (by h
/// descending), with rho_clean and rho_split.
nlohmann::json blood_view(const FlowComplex& fc, const Curation& cur, const Segmentation& seg,
                          const std::vector<int16_t>& tet_label);

/// The compartments alone, from their labelled surface (a segmentation given as input, or a run
/// resumed without the blood pool's view): no atoms, no curation.
nlohmann::json compartments_view(const SurfaceMesh& compartments);

/// The model's other surfaces in the view (each optional).
struct ViewSurfaces {
  const SurfaceMesh* outer = nullptr;        ///< the outer wall
  const SurfaceMesh* cut_vessels = nullptr;  ///< kept by curation, in no compartment
  const SurfaceMesh* valves = nullptr;       ///< the valve planes, label = tag (31-34)
};

/// The view's section of report.html: the page's script, its data (`blood`: blood_view or
/// compartments_view; the other surfaces are added here, reduced) and the recipe the page edits.
std::string view_section(const nlohmann::json& blood, const ViewSurfaces& surfaces, const nlohmann::json& recipe);

/// Base64 of `n` bytes (the pictures' PNG and the view's arrays).
std::string base64(const void* data, size_t n);

}  // namespace heartmesh::view
