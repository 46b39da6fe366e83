"""heartmesh from Python: a contrast-enhanced cardiac CT (or a segmentation made elsewhere) to a
heart model, the same pipeline as the ``heartmesh`` command line.

Arrays are in the file's voxel order, shape (nx, ny, nz), as nibabel's ``get_fdata()`` gives
them; an affine maps voxel indices (i, j, k, 1) to millimetres in the patient's LPS frame
(heartmesh's, DICOM's and ITK's), or in RAS (nibabel's, NIfTI's) with ``ras=True``.

    import heartmesh
    model = heartmesh.run("ct.nii.gz", "out")
    model["compartments"]["LV"]["volume_ml"], model["labels"].shape
    mesh = heartmesh.to_meshio(model["meshes"]["wall"])
"""
import json
import os

from ._core import Error, InvalidInput, InvalidParameter, IoError, stage_names
from . import _core

__all__ = ["run", "curate", "segment", "offset", "mesh", "extract_surface", "to_meshio", "stage_names", "Error", "InvalidInput", "InvalidParameter",
           "IoError"]


def _recipe_json(recipe):
    if recipe is None:
        return ""
    if isinstance(recipe, dict):
        return json.dumps(recipe)
    with open(os.fspath(recipe)) as f:  # a path to a recipe.json
        return f.read()


def run(ct, out_dir, recipe=None, *, affine=None, ras=False, segmentation=None, label_table="totalsegmentator",
        until="report", threads=0):
    """Runs the pipeline into out_dir and returns its summary (summary.json as a dict) with:

    - ``"recipe"``: the run's recipe (replayable, as recipe.json),
    - ``"labels"``: the compartments' label map (int16, the CT's shape; 1 LV, 2 RV, 3 LA, 4 RA,
      5 AO, 6 PA), where the run reached the segmentation,
    - ``"meshes"``: per mesh written (wall, blood, ventricles, heart) a dict of numpy arrays
      ``points`` (n, 3) mm LPS, ``cells`` (m, 4) tetrahedra, ``labels`` (m,).

    ct: a path (NIfTI, NRRD, MetaImage, .rawiv, a DICOM directory), a 3-D array with ``affine``
    (or an (array, affine) pair), or None with ``segmentation``. recipe: None, a dict or a path. segmentation: a label map's
    path, taken straight to wall, meshes and report (label_table: "totalsegmentator", "mmwhs",
    "heartmesh" or a JSON file). until: the last stage (``stage_names()``). Errors raise
    InvalidInput / InvalidParameter (ValueError), IoError (OSError) or Error (RuntimeError).
    """
    if isinstance(ct, tuple):  # (array, affine)
        ct, affine = ct
    out = _core.run(ct, os.fspath(out_dir), _recipe_json(recipe), affine, ras,
                    "" if segmentation is None else os.fspath(segmentation), label_table, until, threads)
    summary = json.loads(out["summary"])
    summary["recipe"] = json.loads(out["recipe"])
    if "labels" in out:
        summary["labels"] = out["labels"]
    summary["meshes"] = dict(out["meshes"])
    if "segmentation" in summary:
        summary["compartments"] = summary["segmentation"]["compartments"]
    return summary


def curate(ct, out_dir, recipe=None, **options):
    """The stages up to curation (the clusters and the left and right parts): run(until="curate")."""
    return run(ct, out_dir, recipe, until="curate", **options)


def segment(ct, out_dir, recipe=None, **options):
    """The stages up to segmentation (compartments, label maps, surfaces): run(until="segment")."""
    return run(ct, out_dir, recipe, until="segment", **options)


def offset(ct, out_dir, recipe=None, **options):
    """The stages up to the wall (distance volume, outer wall, thickness): run(until="offset")."""
    return run(ct, out_dir, recipe, until="offset", **options)


def mesh(ct, out_dir, recipe=None, **options):
    """The stages up to the tetrahedral meshes: run(until="mesh")."""
    return run(ct, out_dir, recipe, until="mesh", **options)


def extract_surface(ct, isovalue, *, affine=None, ras=False):
    """The isosurface of a CT at ``isovalue`` (HU) by marching cubes: (vertices (n, 3) mm LPS,
    triangles (m, 3))."""
    return _core.extract(ct, float(isovalue), affine, ras)


def to_meshio(mesh):
    """A mesh of run()'s ``"meshes"`` as a meshio.Mesh (tetrahedra, cell data "label")."""
    import meshio
    return meshio.Mesh(mesh["points"], [("tetra", mesh["cells"])], cell_data={"label": [mesh["labels"]]})
