// The Python module's compiled part, heartmesh._core (pybind11): the pipeline on a CT given as a
// path or as a numpy array with its affine, and its results read back as numpy arrays. The
// Python package (python/heartmesh/__init__.py) wraps it: summary as a dict, meshio objects.
// Arrays are in the file's voxel order (i, j, k: shape (nx, ny, nz), as nibabel gives them); the
// affine maps (i, j, k, 1) to LPS mm, heartmesh's frame, or to RAS mm with ras=True.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <optional>
#include <string>

#include "heartmesh/error.h"
#include "heartmesh/mesh_io.h"
#include "heartmesh/parallel.h"
#include "heartmesh/pipeline.h"
#include "heartmesh/segmentation_input.h"
#include "heartmesh/surface.h"
#include "heartmesh/volume.h"

namespace py = pybind11;
using namespace heartmesh;

namespace {

using FloatArray = py::array_t<float, py::array::f_style | py::array::forcecast>;
using Affine = py::array_t<double, py::array::c_style | py::array::forcecast>;

/// The grid of an (nx, ny, nz) array whose affine maps voxel indices to LPS (or RAS) mm.
Grid grid_of(const std::array<int64_t, 3>& size, const Affine& affine, bool ras) {
  if (affine.ndim() != 2 || affine.shape(0) != 4 || affine.shape(1) != 4)
    throw InvalidParameter("affine must be a 4 x 4 matrix");
  const auto a = affine.unchecked<2>();
  Grid g;
  g.size = size;
  // RAS to LPS: x and y change sign.
  const auto at = [&](int r, int c) { return (ras && r < 2 ? -1.0 : 1.0) * a(r, c); };
  for (int c = 0; c < 3; ++c) {
    const Vec3 col{at(0, c), at(1, c), at(2, c)};
    const double s = norm(col);
    if (!(s > 0)) throw InvalidParameter("affine column " + std::to_string(c) + " is zero: no voxel spacing");
    g.spacing[c] = s;
    for (int r = 0; r < 3; ++r) g.direction(r, c) = col[r] / s;
  }
  g.origin = {at(0, 3), at(1, 3), at(2, 3)};
  return g;
}

/// A CT from a path (any format heartmesh reads, or a DICOM directory) or from an array.
Volume volume_of(const py::object& ct, const std::optional<Affine>& affine, bool ras, std::vector<std::string>* notes) {
  if (py::isinstance<py::str>(ct) || py::hasattr(ct, "__fspath__"))
    return read_volume(py::str(py::module_::import("os").attr("fspath")(ct)).cast<std::string>(), notes);
  const FloatArray arr = FloatArray::ensure(ct);
  if (!arr || arr.ndim() != 3) throw InvalidParameter("ct must be a path or a 3-D array (nx, ny, nz)");
  if (!affine) throw InvalidParameter("a ct given as an array needs its affine (4 x 4, voxel to LPS mm)");
  Volume v(grid_of({arr.shape(0), arr.shape(1), arr.shape(2)}, *affine, ras));
  std::copy(arr.data(), arr.data() + arr.size(), v.data.begin());  // Fortran order: i fastest, as ours
  return v;
}

py::array_t<int16_t> labels_array(const LabelMap& m) {
  py::array_t<int16_t, py::array::f_style> a({m.grid.size[0], m.grid.size[1], m.grid.size[2]});
  std::copy(m.data.begin(), m.data.end(), a.mutable_data());
  return a;
}

/// Points as an (n, 3) array, mm.
py::array_t<double> points_array(const std::vector<Vec3>& v) {
  py::array_t<double> points({static_cast<py::ssize_t>(v.size()), py::ssize_t{3}});
  auto p = points.mutable_unchecked<2>();
  for (size_t i = 0; i < v.size(); ++i)
    for (int a = 0; a < 3; ++a) p(static_cast<py::ssize_t>(i), a) = v[i][a];
  return points;
}

py::dict mesh_arrays(const TetMesh& m) {
  const py::array_t<double> points = points_array(m.vertices);
  py::array_t<int64_t> cells({static_cast<py::ssize_t>(m.tets.size()), py::ssize_t{4}});
  auto c = cells.mutable_unchecked<2>();
  py::array_t<int16_t> labels(static_cast<py::ssize_t>(m.tet_labels.size()));
  for (size_t t = 0; t < m.tets.size(); ++t) {
    for (int k = 0; k < 4; ++k) c(static_cast<py::ssize_t>(t), k) = m.tets[t][static_cast<size_t>(k)];
    labels.mutable_data()[t] = m.tet_labels[t];
  }
  py::dict d;
  d["points"] = points;
  d["cells"] = cells;
  d["labels"] = labels;
  return d;
}

/// Runs the pipeline; returns the summary (JSON text), the recipe (JSON text), the label map and
/// the meshes written (wall, blood, ventricles, heart: those present).
py::dict run(const py::object& ct, const std::string& out_dir, const std::string& recipe_json,
             const std::optional<Affine>& affine, bool ras, const std::string& segmentation,
             const std::string& label_table, const std::string& until, int threads) {
  set_thread_count(threads);
  Recipe recipe = recipe_json.empty() ? Recipe{} : Recipe::from_json(nlohmann::json::parse(recipe_json));
  RunOptions options;
  options.until = until;
  std::optional<Volume> volume;
  if (!ct.is_none()) volume = volume_of(ct, affine, ras, &options.input_notes);
  std::optional<SegmentationInput> seg;
  if (!segmentation.empty())
    seg = renumber_segmentation(read_label_map(segmentation), segmentation_table(label_table), segmentation);
  if (!volume && !seg) throw InvalidParameter("give a ct or a segmentation");
  PipelineResult res;
  {
    const py::gil_scoped_release release;
    res = seg ? run_pipeline_on_segmentation(*seg, volume ? &*volume : nullptr, recipe, out_dir, options)
              : run_pipeline(*volume, recipe, out_dir, options);
  }
  py::dict out;
  out["summary"] = res.summary.dump();
  out["recipe"] = res.recipe.to_json().dump();
  const std::filesystem::path dir(out_dir);
  if (std::filesystem::exists(dir / "labels.nii.gz"))
    out["labels"] = labels_array(read_label_map(dir / "labels.nii.gz"));
  py::dict meshes;
  for (const char* name : {"wall", "blood", "ventricles", "heart"}) {
    const auto file = dir / (std::string(name) + ".vtu");
    if (std::filesystem::exists(file)) meshes[name] = mesh_arrays(read_vtu(file));
  }
  out["meshes"] = meshes;
  return out;
}

/// The blood-pool isosurface of a CT (the surface stage's marching cubes, no smoothing).
py::tuple extract(const py::object& ct, double isovalue, const std::optional<Affine>& affine, bool ras) {
  const Volume v = volume_of(ct, affine, ras, nullptr);
  const SurfaceMesh s = extract_surface(v, isovalue);
  const py::array_t<double> vertices = points_array(s.vertices);
  py::array_t<int64_t> triangles({static_cast<py::ssize_t>(s.triangles.size()), py::ssize_t{3}});
  auto t = triangles.mutable_unchecked<2>();
  for (size_t i = 0; i < s.triangles.size(); ++i)
    for (int k = 0; k < 3; ++k) t(static_cast<py::ssize_t>(i), k) = s.triangles[i][static_cast<size_t>(k)];
  return py::make_tuple(vertices, triangles);
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "heartmesh's pipeline (C++), wrapped by the heartmesh package";
  // heartmesh's errors as Python exceptions: bad input and parameters are ValueErrors, unreadable
  // or unwritable files OSErrors, the rest RuntimeErrors; the message is the CLI's one line.
  static py::exception<IoError> io(m, "IoError", PyExc_OSError);
  static py::exception<InvalidInput> input(m, "InvalidInput", PyExc_ValueError);
  static py::exception<InvalidParameter> param(m, "InvalidParameter", PyExc_ValueError);
  static py::exception<Error> other(m, "Error", PyExc_RuntimeError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const IoError& e) {
      io(e.what());
    } catch (const InvalidInput& e) {
      input(e.what());
    } catch (const InvalidParameter& e) {
      param(e.what());
    } catch (const Error& e) {
      other(e.what());
    } catch (const nlohmann::json::exception& e) {
      PyErr_SetString(PyExc_ValueError, (std::string("recipe is not valid JSON: ") + e.what()).c_str());
    }
  });
  m.def("run", &run, py::arg("ct"), py::arg("out_dir"), py::arg("recipe_json") = "", py::arg("affine") = py::none(),
        py::arg("ras") = false, py::arg("segmentation") = "", py::arg("label_table") = "totalsegmentator",
        py::arg("until") = "report", py::arg("threads") = 0);
  m.def("extract", &extract, py::arg("ct"), py::arg("isovalue"), py::arg("affine") = py::none(),
        py::arg("ras") = false);
  m.def("stage_names", &stage_names);
}
