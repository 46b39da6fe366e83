// Stage "flow": the Delaunay triangulation of the surface samples, the flow of the distance
// function and its stable manifolds, for the surface components that can hold the heart.
#include "heartmesh/flow.h"

#include "pipeline/stage.h"
#include "pipeline/stages/flow_build.h"

namespace heartmesh::pipeline {

SurfaceMesh chosen_triangles(const Model& m, bool chosen) {
  std::vector<char> keep(m.initial.triangles.size());
  for (size_t t = 0; t < keep.size(); ++t) keep[t] = (m.chosen[static_cast<size_t>(m.component_of[t])] != 0) == chosen;
  return select_triangles(m.initial, keep);
}

void build_chosen_flow(Model& m, nlohmann::json& summary) {
  m.flow = build_flow(chosen_triangles(m, true), {}, &m.flow_timings);
  int64_t in_maxima = 0, n_chosen = 0;
  for (const auto& x : m.flow.maxima) in_maxima += x.in;
  for (char c : m.chosen) n_chosen += c;
  const FlowTimings& ft = m.flow_timings;
  summary["flow"] = {
      {"samples", m.flow.points.size()},
      {"tetrahedra", m.flow.tets.size()},
      {"maxima", m.flow.maxima.size()},
      {"in_maxima", in_maxima},
      {"saddle_pairs", m.flow.saddles.size()},
      {"surface_components",
       {{"total", m.components.size()}, {"triangulated", n_chosen}, {"surface_samples", m.initial.vertices.size()}}},
      {"seconds", {{"delaunay", ft.delaunay}, {"flow", ft.flow}, {"manifolds", ft.manifolds}}}};
}

namespace {

void run_flow(Model& m, StageContext& c) {
  // Only the surface components that can hold the kept heart are triangulated (curate.h,
  // widen_components); curation widens the choice when a component left out could matter.
  m.components = surface_components(m.initial, c.input.grid, m.component_of);
  m.chosen = first_components(m.components);
  build_chosen_flow(m, c.summary);
}

}  // namespace

StageDef flow_stage() {
  StageDef s;
  s.name = "flow";
  s.sections = {"flow"};
  s.run = run_flow;
  s.not_resumable = "the flow is computed from the surface in memory (its file keeps the normals in single precision)";
  return s;
}

}  // namespace heartmesh::pipeline
