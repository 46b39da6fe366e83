// Stage "report": report.html, the pictures and plots of every stage's results (report.h).
#include "heartmesh/report.h"

#include "pipeline/files.h"
#include "pipeline/stage.h"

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
  ri.wall = &m.wall;
  c.summary["timings"]["report"] = 0.0;
  ri.summary = c.summary;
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
