// What the curate stage shares with the flow stage: curation may widen the components chosen
// for triangulation and rebuild the flow.
#pragma once

#include <nlohmann/json.hpp>

#include "pipeline/stage.h"

namespace heartmesh::pipeline {

/// The initial surface's triangles of the chosen (or, with chosen = false, the other) components.
SurfaceMesh chosen_triangles(const Model& m, bool chosen);
/// Builds m.flow from the chosen components and writes the summary's "flow" section.
void build_chosen_flow(Model& m, nlohmann::json& summary);

}  // namespace heartmesh::pipeline
