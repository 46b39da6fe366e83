"""Reads heartmesh exports with real readers and prints what they found, one key=value per line.
Usage: read_back.py vtu FILE | msh FILE | vtp FILE | nii FILE | ply FILE | surface FILE | cells FILE | json FILE | fields FILE | meshio FILE | check FILE | meshcomplete DIR
(run with Debian's /usr/bin/python3)"""
import sys

kind, path = sys.argv[1], sys.argv[2]
if kind == "vtu":
    import vtk
    r = vtk.vtkXMLUnstructuredGridReader()
    r.SetFileName(path)
    r.Update()
    g = r.GetOutput()
    lab = g.GetCellData().GetArray("label")
    print("cells=%d" % g.GetNumberOfCells())
    print("points=%d" % g.GetNumberOfPoints())
    print("label_array=%d" % (1 if lab is not None else 0))
    if lab is not None:
        print("labels=%s" % ",".join(str(int(v)) for v in sorted({lab.GetValue(i) for i in range(lab.GetNumberOfTuples())})))
elif kind == "fields":
    # A .vtu's point and cell arrays (VTK): name:components per array, and for the 3-vectors the
    # largest deviation from unit length and, for fiber and sheet, from orthogonality.
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy
    r = vtk.vtkXMLUnstructuredGridReader()
    r.SetFileName(path)
    r.Update()
    g = r.GetOutput()
    print("cells=%d" % g.GetNumberOfCells())
    for where, data in (("point", g.GetPointData()), ("cell", g.GetCellData())):
        names = []
        for i in range(data.GetNumberOfArrays()):
            a = data.GetArray(i)
            names.append("%s:%d" % (a.GetName(), a.GetNumberOfComponents()))
            v = vtk_to_numpy(a)
            if a.GetNumberOfComponents() == 3:
                print("%s_unit_error=%g" % (a.GetName(), abs((v * v).sum(1) ** 0.5 - 1).max()))
            else:
                print("%s_range=%g,%g" % (a.GetName(), v.min(), v.max()))
        print("%s_arrays=%s" % (where, ",".join(names)))
    f, sh = g.GetCellData().GetArray("fiber"), g.GetCellData().GetArray("sheet")
    if f is not None and sh is not None:
        print("fiber_sheet_dot=%g" % abs((vtk_to_numpy(f) * vtk_to_numpy(sh)).sum(1)).max())
elif kind == "check":
    # Gmsh's own mesh check (gmsh FILE -check): its Error and Warning lines (duplicate nodes,
    # duplicate elements, isolated nodes) counted.
    import subprocess
    r = subprocess.run(["gmsh", path, "-check"], capture_output=True, text=True)
    lines = (r.stdout + r.stderr).splitlines()
    errors = [l for l in lines if l.startswith("Error")]
    warnings = [l for l in lines if l.startswith("Warning")]
    print("exit=%d" % r.returncode)
    print("errors=%d" % len(errors))
    print("warnings=%d" % len(warnings))
    print("first=%s" % (errors + warnings + [""])[0])
elif kind == "meshcomplete":
    # An svMultiPhysics mesh-complete folder, read with VTK: ids from 1 and consistent (each face's
    # GlobalNodeID is the volume point at the same place, its GlobalElementID a tetrahedron that
    # holds the triangle's three nodes, one ModelFaceID per face file, distinct across files), and
    # the exterior's edges that are not in exactly two triangles counted.
    import glob, os
    import numpy as np
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy
    def read(p, xml):
        r = xml()
        r.SetFileName(p)
        r.Update()
        return r.GetOutput()
    vol = read(os.path.join(path, "mesh-complete.mesh.vtu"), vtk.vtkXMLUnstructuredGridReader)
    pts = vtk_to_numpy(vol.GetPoints().GetData())
    conn = vtk_to_numpy(vol.GetCells().GetConnectivityArray()).reshape(-1, 4)
    problems = []
    nid = vtk_to_numpy(vol.GetPointData().GetArray("GlobalNodeID"))
    eid = vtk_to_numpy(vol.GetCellData().GetArray("GlobalElementID"))
    if not (nid == np.arange(1, len(pts) + 1)).all(): problems.append("volume GlobalNodeID")
    if not (eid == np.arange(1, len(conn) + 1)).all(): problems.append("volume GlobalElementID")
    ids, total = [], 0
    for f in sorted(glob.glob(os.path.join(path, "mesh-surfaces", "*.vtp"))):
        s = read(f, vtk.vtkXMLPolyDataReader)
        name = os.path.basename(f)
        g = vtk_to_numpy(s.GetPointData().GetArray("GlobalNodeID")) - 1
        e = vtk_to_numpy(s.GetCellData().GetArray("GlobalElementID")) - 1
        m = np.unique(vtk_to_numpy(s.GetCellData().GetArray("ModelFaceID")))
        tri = vtk_to_numpy(s.GetPolys().GetConnectivityArray()).reshape(-1, 3)
        total += len(tri)
        if g.min() < 0 or g.max() >= len(pts) or not np.allclose(vtk_to_numpy(s.GetPoints().GetData()), pts[g]):
            problems.append(name + " GlobalNodeID")
        nodes = g[tri]
        held = [(np.isin(nodes[k], conn[e[k]])).all() for k in range(len(tri))]
        if not all(held): problems.append(name + " GlobalElementID")
        if len(m) != 1: problems.append(name + " ModelFaceID")
        ids.append(int(m[0]))
    ext = read(os.path.join(path, "mesh-complete.exterior.vtp"), vtk.vtkXMLPolyDataReader)
    if ext.GetNumberOfCells() != total: problems.append("exterior")
    if len(set(ids)) != len(ids): problems.append("ModelFaceIDs repeat")
    # The exterior closed: every edge (by global node ids) in exactly two of its triangles.
    et = vtk_to_numpy(ext.GetPointData().GetArray("GlobalNodeID"))[
        vtk_to_numpy(ext.GetPolys().GetConnectivityArray()).reshape(-1, 3)]
    edges = np.sort(np.concatenate([et[:, [0, 1]], et[:, [1, 2]], et[:, [2, 0]]]), axis=1)
    _, uses = np.unique(edges, axis=0, return_counts=True)
    print("open_edges=%d" % int((uses != 2).sum()))
    print("faces=%d" % len(ids))
    print("face_ids=%s" % ",".join(str(i) for i in sorted(ids)))
    print("problems=%s" % ";".join(problems))
elif kind == "digest":
    # A mesh's arrays, read by VTK and by meshio: sums that a test compares with the mesh written
    # (the points' coordinate sum, the connectivity's sum, each cell array's sum, per reader;
    # a .vtp by VTK only).
    import meshio
    import numpy as np
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy
    r = vtk.vtkXMLPolyDataReader() if path.endswith(".vtp") else vtk.vtkXMLUnstructuredGridReader()
    r.SetFileName(path)
    r.Update()
    g = r.GetOutput()
    conn = vtk_to_numpy(g.GetPolys().GetConnectivityArray() if path.endswith(".vtp") else g.GetCells().GetConnectivityArray())
    print("vtk_points=%d" % g.GetNumberOfPoints())
    print("vtk_cells=%d" % g.GetNumberOfCells())
    print("vtk_point_sum=%.6f" % vtk_to_numpy(g.GetPoints().GetData()).astype(np.float64).sum())
    print("vtk_conn_sum=%d" % conn.astype(np.int64).sum())
    for i in range(g.GetCellData().GetNumberOfArrays()):
        a = g.GetCellData().GetArray(i)
        print("vtk_cell_%s_sum=%.6f" % (a.GetName(), vtk_to_numpy(a).astype(np.float64).sum()))
    if path.endswith(".vtp"): sys.exit(0)  # meshio 5 reads no .vtp
    m = meshio.read(path)
    print("meshio_points=%d" % len(m.points))
    print("meshio_cells=%d" % sum(len(c.data) for c in m.cells))
    print("meshio_point_sum=%.6f" % m.points.astype(np.float64).sum())
    print("meshio_conn_sum=%d" % sum(int(c.data.astype(np.int64).sum()) for c in m.cells))
    for name, blocks in m.cell_data.items():
        print("meshio_cell_%s_sum=%.6f" % (name, sum(float(np.asarray(b, np.float64).sum()) for b in blocks)))
elif kind == "meshio":
    import meshio
    m = meshio.read(path)
    print("points=%d" % len(m.points))
    print("cells=%s" % ",".join("%s:%d" % (c.type, len(c.data)) for c in m.cells))
    print("cell_data=%s" % ",".join(sorted(m.cell_data)))
    print("point_data=%s" % ",".join(sorted(m.point_data)))
elif kind == "json":
    import json
    def flat(prefix, x):
        if isinstance(x, dict):
            for k, v in x.items():
                flat(prefix + k + ".", v) if isinstance(v, dict) else print("%s%s=%s" % (prefix, k, v))
    flat("", json.load(open(path)).get("compartments", {}))
elif kind == "vtp":
    import vtk
    r = vtk.vtkXMLPolyDataReader()
    r.SetFileName(path)
    r.Update()
    g = r.GetOutput()
    print("cells=%d" % g.GetNumberOfCells())
    lab = g.GetCellData().GetArray("label")
    print("label_array=%d" % (1 if lab is not None else 0))
    if lab is not None:
        print("labels=%s" % ",".join(str(int(v)) for v in sorted({lab.GetValue(i) for i in range(lab.GetNumberOfTuples())})))
elif kind == "msh":
    import gmsh
    gmsh.initialize(["-v", "0"])
    gmsh.open(path)
    n = 0
    for dim in (2, 3):
        types, tags, _ = gmsh.model.mesh.getElements(dim)
        n += sum(len(t) for t in tags)
        if dim == 3:
            print("tets=%d" % sum(len(t) for t in tags))
    print("elements=%d" % n)
    groups = gmsh.model.getPhysicalGroups()
    print("groups=%s" % ",".join("%d:%d:%s" % (d, t, gmsh.model.getPhysicalName(d, t)) for d, t in groups))
    gmsh.finalize()
elif kind == "nii":
    import vtk
    r = vtk.vtkNIFTIImageReader()
    r.SetFileName(path)
    r.Update()
    d = r.GetOutput().GetDimensions()
    rng = r.GetOutput().GetScalarRange()
    print("dims=%d,%d,%d" % d)
    print("max=%d" % int(rng[1]))
elif kind == "cells":
    # A mesh of 10-node tetrahedra or hexahedra. .msh: Gmsh's element counts by type and the
    # smallest Jacobian determinant Gmsh finds at its 4th-order Gauss points and at the nodes;
    # .vtu: VTK's cell types and the summed cell volume (vtkCellSizeFilter). Both: meshio's cell
    # blocks, the connectivity's sum and a digest of the cells' nodes in meshio's (VTK's) order.
    import numpy as np
    if path.endswith(".msh"):
        import gmsh
        gmsh.initialize(["-v", "0"])
        gmsh.open(path)
        counts, worst = [], float("inf")
        for dim in (2, 3):
            types, tags, _ = gmsh.model.mesh.getElements(dim)
            for t, tg in zip(types, tags):
                counts.append("%d:%d" % (t, len(tg)))
                if dim == 3:
                    for scheme in ("Gauss4", "Lagrange"):
                        if scheme == "Gauss4":
                            local, _ = gmsh.model.mesh.getIntegrationPoints(t, scheme)
                        else:
                            local = gmsh.model.mesh.getElementProperties(t)[4]
                        _, det, _ = gmsh.model.mesh.getJacobians(t, local)
                        worst = min(worst, float(np.min(det)))
        print("gmsh_types=%s" % ",".join(counts))
        print("gmsh_min_det=%.6g" % worst)
        groups = gmsh.model.getPhysicalGroups()
        print("groups=%d" % len(groups))
        gmsh.finalize()
    else:
        import vtk
        from vtk.util.numpy_support import vtk_to_numpy
        r = vtk.vtkXMLUnstructuredGridReader()
        r.SetFileName(path)
        r.Update()
        g = r.GetOutput()
        types = vtk_to_numpy(g.GetCellTypesArray())
        print("vtk_types=%s" % ",".join("%d:%d" % (t, (types == t).sum()) for t in sorted(set(types.tolist()))))
        cs = vtk.vtkCellSizeFilter()
        cs.SetInputData(g)
        cs.ComputeVolumeOn()
        cs.Update()
        print("vtk_volume=%.6f" % vtk_to_numpy(cs.GetOutput().GetCellData().GetArray("Volume")).sum())
    import meshio
    m = meshio.read(path)
    vol = [c for c in m.cells if c.type in ("tetra10", "hexahedron")]
    print("meshio_cells=%s" % ",".join("%s:%d" % (c.type, len(c.data)) for c in vol))
    print("meshio_conn_sum=%d" % sum(int(c.data.astype(np.int64).sum()) for c in vol))
    # Each cell's nodes weighted by their place in it, summed over the cells: the same for two
    # files that hold the same elements in any order, different where their node orders differ.
    w = np.array([1.0, 2.0, 3.0])
    digest = sum(float(((m.points[c.data] @ w) * np.arange(1, c.data.shape[1] + 1)).sum()) for c in vol)
    print("meshio_order_digest=%.3f" % digest)
elif kind == "surface":
    # A closed surface (.vtp, .stl or .ply) as VTK reads it: triangles, the edges not shared by
    # exactly two triangles (vtkFeatureEdges), the enclosed volume (vtkMassProperties), labels;
    # and, for .stl, meshio's triangle count (meshio 5 fails on a binary PLY whose face element has
    # a property after its vertex list, such as our label).
    import vtk
    ext = path.rsplit(".", 1)[1]
    r = {"vtp": vtk.vtkXMLPolyDataReader, "stl": vtk.vtkSTLReader, "ply": vtk.vtkPLYReader}[ext]()
    r.SetFileName(path)
    r.Update()
    g = r.GetOutput()
    print("triangles=%d" % g.GetNumberOfCells())
    fe = vtk.vtkFeatureEdges()
    fe.SetInputData(g)
    fe.BoundaryEdgesOn(); fe.NonManifoldEdgesOn(); fe.FeatureEdgesOff(); fe.ManifoldEdgesOff()
    fe.Update()
    print("open_edges=%d" % fe.GetOutput().GetNumberOfCells())
    mp = vtk.vtkMassProperties()
    mp.SetInputData(g)
    mp.Update()
    print("volume_mm3=%.3f" % mp.GetVolume())
    lab = g.GetCellData().GetArray("label")
    if lab is not None:
        print("labels=%s" % ",".join(str(int(v)) for v in sorted({lab.GetValue(i) for i in range(lab.GetNumberOfTuples())})))
    if ext == "stl":
        import meshio
        m = meshio.read(path)
        print("meshio_triangles=%d" % sum(len(c.data) for c in m.cells if c.type == "triangle"))
elif kind == "ply":
    import vtk
    r = vtk.vtkPLYReader()
    r.SetFileName(path)
    r.Update()
    print("cells=%d" % r.GetOutput().GetNumberOfCells())
