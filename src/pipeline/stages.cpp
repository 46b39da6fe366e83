// The table of built-in stages. A new stage is a file in stages/ defining its StageDef and a
// row here.
#include "pipeline/stage.h"

namespace heartmesh::pipeline {

StageDef surface_stage();
StageDef flow_stage();
StageDef curate_stage();
StageDef segment_stage();
StageDef offset_stage();
StageDef mesh_stage();
StageDef fibres_stage();
StageDef surfaces_stage();
StageDef report_stage();

const std::vector<StageDef>& builtin_stages() {
  static const std::vector<StageDef> table = {
      surface_stage(), flow_stage(),   curate_stage(),   segment_stage(), offset_stage(),
      mesh_stage(),    fibres_stage(), surfaces_stage(), report_stage(),
  };
  return table;
}

}  // namespace heartmesh::pipeline
