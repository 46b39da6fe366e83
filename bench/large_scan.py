"""A large fine scan for bench/large.sh: a CT (NIfTI) resampled with VTK onto a 0.4 mm grid of
512 x 512 x 500 voxels about the same centre, padded with air (-1000 HU), written as NIfTI.
Usage: large_scan.py IN.nii.gz OUT.nii.gz   (Debian's /usr/bin/python3 with VTK)"""
import sys

import vtk

r = vtk.vtkNIFTIImageReader()
r.SetFileName(sys.argv[1])
r.Update()
img = r.GetOutput()
ox, oy, oz = img.GetOrigin()
sx, sy, sz = img.GetSpacing()
nx, ny, nz = img.GetDimensions()
centre = [ox + sx * (nx - 1) / 2, oy + sy * (ny - 1) / 2, oz + sz * (nz - 1) / 2]
size, h = (512, 512, 500), 0.4
s = vtk.vtkImageReslice()
s.SetInputData(img)
s.SetInterpolationModeToLinear()
s.SetBackgroundLevel(-1000)
s.SetOutputSpacing(h, h, h)
s.SetOutputOrigin(*[c - h * (n - 1) / 2 for c, n in zip(centre, size)])
s.SetOutputExtent(0, size[0] - 1, 0, size[1] - 1, 0, size[2] - 1)
s.Update()
w = vtk.vtkNIFTIImageWriter()
w.SetInputData(s.GetOutput())
w.SetFileName(sys.argv[2])
if r.GetQFormMatrix() is not None:
    w.SetQFormMatrix(r.GetQFormMatrix())
if r.GetSFormMatrix() is not None:
    w.SetSFormMatrix(r.GetSFormMatrix())
w.SetQFac(r.GetQFac())
w.Write()
print("wrote %s: %d x %d x %d at %.2f mm" % (sys.argv[2], size[0], size[1], size[2], h))
