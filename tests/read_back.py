"""Reads heartmesh exports with real readers and prints what they found, one key=value per line.
Usage: read_back.py vtu FILE | msh FILE | vtp FILE | nii FILE | ply FILE | json FILE   (run with Debian's /usr/bin/python3)"""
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
elif kind == "ply":
    import vtk
    r = vtk.vtkPLYReader()
    r.SetFileName(path)
    r.Update()
    print("cells=%d" % r.GetOutput().GetNumberOfCells())
