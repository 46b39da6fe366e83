// The stage loop (stage.h) and the public entry points (pipeline.h).
#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <utility>

#include "core/atomic_file.h"
#include "heartmesh/error.h"
#include "heartmesh/labels.h"
#include "heartmesh/parallel.h"
#include "pipeline/files.h"
#include "pipeline/stage.h"

namespace heartmesh {
namespace fs = std::filesystem;
using nlohmann::json;

namespace pipeline {
namespace {

struct Stopwatch {
  std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
  double seconds() const { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); }
};

size_t stage_index(const std::vector<StageDef>& stages, const std::string& name) {
  for (size_t i = 0; i < stages.size(); ++i)
    if (stages[i].name == name) return i;
  std::string known;
  for (const auto& s : stages) known += (known.empty() ? "" : ", ") + s.name;
  throw InvalidParameter("unknown stage '" + name + "' (" + known + ")");
}

/// The summary an earlier run left for the stages before `from`, without what the stages from
/// `from` on wrote into it (they run again, or, when they do not, their results no longer
/// belong to the earlier stages' files). Refuses when a stage before `from` did not finish.
json earlier_summary(const std::vector<StageDef>& stages, size_t from, const fs::path& out) {
  const std::string start = "cannot start at '" + stages[from].name + "': ";
  if (!fs::exists(out / files::kStagesSummary)) throw InvalidInput(start + out.string() + " holds no earlier run");
  json s = json::parse(std::ifstream(out / files::kStagesSummary));
  for (size_t j = 0; j < from; ++j) {
    if (!s.contains("timings") || !s["timings"].contains(stages[j].name))
      throw InvalidInput(start + out.string() + " holds no results of stage '" + stages[j].name + "'");
    for (const auto& f : stages[j].kept)
      if (!fs::exists(out / f)) {
        std::string msg = start + out.string();
        msg += " holds no ";
        msg += f;
        throw InvalidInput(msg);
      }
  }
  for (size_t j = from; j < stages.size(); ++j) {
    for (const auto& key : stages[j].sections) s.erase(key);
    if (s.contains("timings")) s["timings"].erase(stages[j].name);
  }
  return s;
}

}  // namespace

void StageContext::note(const std::string& line) { summary["notes"].push_back(line); }

bool StageContext::wants(const char* format, const std::string& name) const {
  if (recipe.output.has(format)) return true;
  std::error_code ec;
  fs::remove_all(out / name, ec);
  return false;
}

void write_json(const json& j, const fs::path& p) {
  write_atomically(p, [&](const fs::path& tmp) {
    std::ofstream os(tmp);
    os << j.dump(2) << "\n";
    if (!os) throw IoError("cannot write " + p.string());
  });
}

namespace {

/// An exclusive lock on a run's output folder (flock on OUT/.heartmesh.lock), held while the run
/// writes it; the system releases it when the process ends, however it ends.
class FolderLock {
 public:
  explicit FolderLock(const fs::path& out) : path_(out / ".heartmesh.lock") {
    fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw IoError("cannot write " + out.string() + ": cannot create " + path_.filename().string());
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      ::close(fd_);
      throw IoError("output folder " + out.string() +
                    " is being written by another heartmesh run: wait for it to end or choose another -o");
    }
  }
  ~FolderLock() {
    std::error_code ec;
    fs::remove(path_, ec);
    ::close(fd_);
  }
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

 private:
  fs::path path_;
  int fd_ = -1;
};

/// Removes what runs killed while writing left (write_atomically's "name.part-PID.ext" files).
void remove_partial_files(const fs::path& out) {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(out, ec))
    if (e.is_regular_file(ec) && e.path().filename().string().find(".part-") != std::string::npos)
      fs::remove(e.path(), ec);
}

}  // namespace

PipelineResult run_stages(const std::vector<StageDef>& stages, const Volume& input, const Recipe& recipe,
                          const fs::path& out, const RunOptions& opt) {
  const size_t from = stage_index(stages, opt.from), until = stage_index(stages, opt.until);
  if (until < from) throw InvalidParameter("stage '" + opt.until + "' comes before '" + opt.from + "'");
  recipe.validate();
  if (!stages[from].not_resumable.empty())
    throw InvalidInput("cannot start at '" + stages[from].name + "': " + stages[from].not_resumable);
  PipelineResult res;
  res.recipe = recipe;
  json& summary = res.summary;
  fs::create_directories(out);
  const FolderLock lock(out);
  remove_partial_files(out);
  std::error_code ec;
  // A stale summary or report must not vouch for a new run that may fail.
  fs::remove(out / files::kSummary, ec);
  fs::remove(out / files::kReport, ec);
  if (from > 0) summary = earlier_summary(stages, from, out);
  if (summary.is_object()) summary.erase("notes");  // this run's own (StageContext::note)
  if (!opt.input_notes.empty()) summary["input"]["notes"] = opt.input_notes;
  Model model;
  model.input = &input;
  StageContext ctx{input, res.recipe, summary, out, {}};
  for (size_t j = 0; j < from; ++j)
    if (stages[j].load) stages[j].load(model, ctx);
  const Stopwatch total;
  for (size_t j = from; j <= until; ++j) {
    const StageDef& s = stages[j];
    if (opt.log) opt.log(s.name, 0.0, 0.0);
    const Stopwatch w;
    // The previous stage's deferred writes run beside this stage.
    const std::vector<std::function<void()>> pending = std::exchange(ctx.deferred, {});
    parallel_invoke([&] { s.run(model, ctx); },
                    [&] {
                      for (const auto& f : pending) f();
                    });
    if (s.release) s.release(model);
    summary["timings"][s.name] = w.seconds();
    summary["peak_memory_mb"] = peak_memory_mb();
    if (opt.log) opt.log(s.name, 1.0, w.seconds());
    // What a later run that starts at the next stage reads back.
    if (j + 1 < stages.size() && stages[j + 1].not_resumable.empty()) write_json(summary, out / files::kStagesSummary);
  }
  for (const auto& f : ctx.deferred) f();
  summary["timings"]["total"] = total.seconds();
  summary["peak_memory_mb"] = peak_memory_mb();
  write_json(res.recipe.to_json(), out / files::kRecipe);
  write_json(summary, out / files::kSummary);
  return res;
}

}  // namespace pipeline

std::vector<std::string> stage_names() {
  std::vector<std::string> names;
  for (const auto& s : pipeline::builtin_stages()) names.push_back(s.name);
  return names;
}

PipelineResult run_pipeline(const Volume& ct, const Recipe& recipe, const fs::path& out, const RunOptions& options) {
  return pipeline::run_stages(pipeline::builtin_stages(), ct, recipe, out, options);
}

PipelineResult run_pipeline_on_segmentation(const SegmentationInput& seg, const Volume* ct, const Recipe& recipe,
                                            const fs::path& out, const RunOptions& options) {
  std::vector<pipeline::StageDef> table = {pipeline::labels_stage(seg)};
  const auto& builtin = pipeline::builtin_stages();
  bool after_segment = false;
  for (const auto& s : builtin) {
    if (after_segment) table.push_back(s);
    after_segment = after_segment || s.name == "segment";
  }
  Volume shown;
  if (ct && !ct->grid.same_geometry(seg.labels.grid, 1e-3))
    throw InvalidInput("the segmentation " + seg.source +
                       " is not on the CT's grid (size, spacing, origin and axes must agree): resample it onto the CT");
  if (!ct) {
    shown = Volume(seg.labels.grid, -100.f);
    for (size_t i = 0; i < shown.data.size(); ++i) {
      const int16_t l = seg.labels.data[i];
      shown.data[i] = is_compartment(l) ? 300.f : l == kMyocardium ? 100.f : -100.f;
    }
  }
  RunOptions o = options;
  if (o.from == "surface") o.from = "labels";
  return pipeline::run_stages(table, ct ? *ct : shown, recipe, out, o);
}

PipelineResult run_pipeline(const Volume& ct, const Recipe& recipe, const fs::path& out, const std::string& until,
                            const StageLog& log) {
  RunOptions o;
  o.until = until;
  o.log = log;
  return run_pipeline(ct, recipe, out, o);
}

}  // namespace heartmesh
