// The curate stage's section of summary.json: what it writes, and the rho sweep read back by a
// run resumed at a later stage (the report plots it).
#pragma once

#include <vector>

#include <nlohmann/json.hpp>

#include "heartmesh/curate.h"

namespace heartmesh::pipeline {

/// The summary's rho sweeps (section "curation"), rows [rho, clusters, largest_ml, second_ml].
inline constexpr const char* kCleanSweepKey = "clean_sweep [rho, clusters, largest_ml, second_ml]";
inline constexpr const char* kSplitSweepKey = "split_sweep [rho, clusters, largest_ml, second_ml]";

nlohmann::json sweep_json(const std::vector<RhoSample>& sweep);

/// The clean sweep of a summary's "curation" section; empty when it has none.
std::vector<RhoSample> clean_sweep_from_summary(const nlohmann::json& summary);

}  // namespace heartmesh::pipeline
