// Stage "report": report.html, the pictures and plots of every stage's results (report.h).
#include "heartmesh/report.h"

#include "pipeline/files.h"
#include "pipeline/stage.h"
#include "pipeline/stages/curation_summary.h"

namespace heartmesh::pipeline {

namespace {

void run_report(Model& m, StageContext& c) {
  ReportInputs ri;
  ri.ct = m.input;
  ri.labels = &m.labels;
  ri.distance = &m.distance;
  ri.initial = &m.initial;
  ri.curated = &m.curated;
  ri.discarded = &m.discarded;
  ri.compartments = &m.compartments;
  ri.cut_vessels = &m.cut_vessels;
  ri.outer = &m.outer;
  ri.valves = &m.valves;
  ri.wall = &m.wall;
  if (!m.ventricles.tets.empty()) {
    ri.ventricles = &m.ventricles;
    ri.fibres = &m.fibres;
    ri.long_axis = m.long_axis;
  }
  // The curation in memory, or, resumed at a later stage, as the summary recorded it.
  if (!m.curation.clean_sweep.empty()) {
    ri.clean_sweep = m.curation.clean_sweep;
    ri.rho_clean = m.curation.rho_clean;
    ri.rho_split = m.curation.rho_split;
  } else if (c.summary.contains("curation")) {
    ri.clean_sweep = clean_sweep_from_summary(c.summary);
    ri.rho_clean = c.summary["curation"].value("rho_clean", 0.0);
    ri.rho_split = c.summary["curation"].value("rho_split", 0.0);
  }
  c.summary["timings"]["report"] = 0.0;
  ri.summary = c.summary;
  if (!m.view.is_null()) ri.view = &m.view;
  ri.recipe = c.recipe.to_json();
  write_report(ri, c.file(files::kReport));
}

}  // namespace

StageDef report_stage() {
  StageDef s;
  s.name = "report";
  s.run = run_report;
  return s;
}

}  // namespace heartmesh::pipeline
