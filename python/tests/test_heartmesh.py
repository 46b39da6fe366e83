"""The Python module: runs from a path and from an array with its affine (LPS and RAS), the
results as numpy arrays and meshio meshes, a segmentation as input, and errors as exceptions.
Run by scripts/test.sh: PYTHONPATH=build/python /usr/bin/python3 -m pytest python/tests."""
import json
import os
import subprocess

import numpy as np
import pytest

import heartmesh

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CLI = os.environ.get("HEARTMESH_CLI", os.path.join(ROOT, "build", "heartmesh"))
FAST = {"mesh": {"lattice_mm": 2.0}}


@pytest.fixture(scope="module")
def phantom(tmp_path_factory):
    """The tiny phantom CT and its truth label map, written by the CLI."""
    d = tmp_path_factory.mktemp("phantom")
    subprocess.run([CLI, "phantom", "-q", "--size", "tiny", "-o", str(d / "ct.nii.gz"), "--labels",
                    str(d / "truth.nii.gz")], check=True)
    return d


@pytest.fixture(scope="module")
def model(phantom, tmp_path_factory):
    return heartmesh.run(phantom / "ct.nii.gz", tmp_path_factory.mktemp("run"), recipe=FAST)


def nifti(path):
    """A NIfTI file's voxels in file order (nx, ny, nz) and its sform (voxel to RAS mm), by VTK."""
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy
    r = vtk.vtkNIFTIImageReader()
    r.SetFileName(str(path))
    r.Update()
    img = r.GetOutput()
    nx, ny, nz = img.GetDimensions()
    a = vtk_to_numpy(img.GetPointData().GetScalars()).reshape(nz, ny, nx).transpose(2, 1, 0)
    m = r.GetSFormMatrix() or r.GetQFormMatrix()
    # VTK keeps the spacing on the image and the axes and origin in the matrix (to RAS mm).
    rotation = np.array([[m.GetElement(i, j) for j in range(4)] for i in range(4)])
    return np.asarray(a, dtype=np.float32), rotation @ np.diag(list(img.GetSpacing()) + [1.0])


def test_import_and_stages():
    assert heartmesh.stage_names()[0] == "surface"
    assert "report" in heartmesh.stage_names()


def test_a_run_gives_its_summary_labels_and_meshes(model, phantom):
    assert model["segmentation"]["naming"] == "automatic"
    assert model["compartments"]["LV"]["volume_ml"] > 10
    ct, _ = nifti(phantom / "ct.nii.gz")
    labels = model["labels"]
    assert labels.shape == ct.shape and labels.dtype == np.int16
    assert set(np.unique(labels)) <= set(range(7)) and (labels == 1).sum() > 0
    wall = model["meshes"]["wall"]
    assert wall["points"].shape[1] == 3 and wall["cells"].shape[1] == 4
    assert len(wall["labels"]) == len(wall["cells"])
    assert wall["cells"].max() < len(wall["points"])
    assert set(np.unique(wall["labels"])) <= {1, 2, 3, 4, 5, 6}
    assert model["mesh"]["wall"]["tetrahedra"] == len(wall["cells"])
    assert model["recipe"]["mesh"]["lattice_mm"] == 2.0


def test_meshio_reads_what_to_meshio_makes(model, tmp_path):
    import meshio
    m = heartmesh.to_meshio(model["meshes"]["blood"])
    m.write(tmp_path / "blood.vtu")
    back = meshio.read(tmp_path / "blood.vtu")
    assert len(back.cells_dict["tetra"]) == len(model["meshes"]["blood"]["cells"])
    assert np.array_equal(back.cell_data["label"][0], model["meshes"]["blood"]["labels"])


def test_an_array_with_its_affine_gives_the_files_labels(phantom, tmp_path):
    ct, ras = nifti(phantom / "ct.nii.gz")
    from_file = heartmesh.run(phantom / "ct.nii.gz", tmp_path / "file", until="segment")
    from_ras = heartmesh.segment(ct, tmp_path / "ras", affine=ras, ras=True)
    lps = np.diag([-1.0, -1.0, 1.0, 1.0]) @ ras
    from_lps = heartmesh.segment((ct, lps), tmp_path / "lps")
    assert "offset" not in from_lps and "segmentation" in from_lps
    assert np.array_equal(from_file["labels"], from_ras["labels"])
    assert np.array_equal(from_file["labels"], from_lps["labels"])


def test_a_segmentation_with_a_json_table(phantom, tmp_path):
    # The truth map holds clutter labels 8-11 (bone, vessel, bridge, lung) besides 1-7: the
    # heartmesh table refuses them, a JSON table naming them "ignore" takes the map.
    with pytest.raises(ValueError, match="does not name"):
        heartmesh.run(None, tmp_path / "refused", segmentation=phantom / "truth.nii.gz", label_table="heartmesh")
    table = {str(v): n for v, n in [(1, "LV"), (2, "RV"), (3, "LA"), (4, "RA"), (5, "AO"), (6, "PA"),
                                    (7, "myocardium"), (8, "ignore"), (9, "ignore"), (10, "ignore"), (11, "ignore")]}
    (tmp_path / "table.json").write_text(json.dumps(table))
    m = heartmesh.run(None, tmp_path / "seg", recipe=FAST, segmentation=phantom / "truth.nii.gz",
                      label_table=str(tmp_path / "table.json"))
    assert m["segmentation"]["naming"] == "segmentation"
    # The tiny phantom's 3.5 mm voxels: smoothing the map by half a voxel takes a few percent off
    # its thinnest vessel (the 2 % on real label maps is SegmentationCli's, in the C++ suite).
    for name, c in m["compartments"].items():
        assert abs(c["volume_ml"] / c["label_map_ml"] - 1) < 0.1, name
    assert "wall" in m["meshes"]


def test_errors_are_python_exceptions(tmp_path):
    with pytest.raises(OSError, match="file not found"):
        heartmesh.run(tmp_path / "absent.nii.gz", tmp_path / "out")
    with pytest.raises(ValueError, match="affine"):
        heartmesh.run(np.zeros((4, 4, 4), np.float32), tmp_path / "out")
    with pytest.raises(ValueError, match="4 x 4"):
        heartmesh.run(np.zeros((4, 4, 4), np.float32), tmp_path / "out", affine=np.eye(3))
    with pytest.raises(ValueError):
        heartmesh.run(None, tmp_path / "out")
    with pytest.raises(ValueError, match="unknown recipe key"):
        heartmesh.run(np.zeros((4, 4, 4), np.float32), tmp_path / "out", affine=np.eye(4), recipe={"mesh": {"x": 1}})
    assert issubclass(heartmesh.InvalidInput, ValueError) and issubclass(heartmesh.IoError, OSError)


def test_extract_surface_of_a_ball():
    n = 40
    i, j, k = np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij")
    ct = np.where((i - 20.0) ** 2 + (j - 20.0) ** 2 + (k - 20.0) ** 2 <= 100.0, 300.0, 0.0).astype(np.float32)
    v, t = heartmesh.extract_surface(ct, 150.0, affine=np.diag([0.5, 0.5, 0.5, 1.0]))
    r = np.linalg.norm(v - 10.0, axis=1)  # centre at voxel 20 = 10 mm
    assert t.shape[1] == 3 and len(t) > 1000
    assert abs(r.mean() - 5.0) < 0.3
