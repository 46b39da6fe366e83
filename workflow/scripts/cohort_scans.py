"""The scans of a cohort and the memory a run of each needs (workflow/Snakefile)."""
import csv
import gzip
import os
import struct

SCAN_SUFFIXES = (".nii.gz", ".nii", ".nrrd", ".mha", ".rawiv")


def scan_id(name):
    """A file's or folder's name without the scan suffix, as Snakemake's wildcard allows it."""
    for s in SCAN_SUFFIXES:
        if name.endswith(s):
            name = name[: -len(s)]
            break
    return "".join(c if c.isalnum() or c in "._-" else "_" for c in name)


def list_scans(where):
    """{id: path}: every scan file of a folder and every subfolder holding files (a DICOM series),
    or the rows (id,path) of a CSV list."""
    scans = {}
    if os.path.isdir(where):
        for name in sorted(os.listdir(where)):
            p = os.path.join(where, name)
            if os.path.isfile(p) and name.endswith(SCAN_SUFFIXES):
                scans[scan_id(name)] = p
            elif os.path.isdir(p) and any(os.path.isfile(os.path.join(p, f)) for f in os.listdir(p)):
                scans[scan_id(name)] = p
    elif where.endswith(".csv"):
        base = os.path.dirname(os.path.abspath(where))
        with open(where, newline="") as f:
            for row in csv.DictReader(f):
                if not row.get("id") or not row.get("path"):
                    raise ValueError("%s: every row needs an id and a path" % where)
                scans[scan_id(row["id"])] = os.path.join(base, row["path"])
    else:
        raise ValueError("config scans=%s is neither a folder nor a .csv list" % where)
    if not scans:
        raise ValueError("config scans=%s holds no scan (%s files or DICOM folders)" % (where, ", ".join(SCAN_SUFFIXES)))
    return scans


def voxels(path):
    """The voxel count from a NIfTI header, or None (other formats, unreadable headers)."""
    try:
        opener = gzip.open if path.endswith(".gz") else open
        with opener(path, "rb") as f:
            h = f.read(348)
        for endian in "<>":
            if struct.unpack(endian + "i", h[:4])[0] == 348:
                dim = struct.unpack(endian + "8h", h[40:56])
                n = 1
                for d in dim[1 : 1 + min(max(dim[0], 1), 7)]:
                    n *= max(d, 1)
                return n
    except (OSError, EOFError, struct.error):
        return None
    return None


# A run's peak memory: about 1.6 GB for the meshes at the default 1 mm lattice whatever the grid
# (the real CT, 2.5 M voxels, peaks at 1.6 GB; docs/cohorts.md), plus the grid's own volumes (the
# CT as read and smoothed, the label maps: 16 bytes per voxel with a margin). 6 GB where the
# header does not say (a DICOM folder, NRRD, MetaImage).
def memory_mb(path):
    n = voxels(path)
    if n is None:
        return 6144
    return int(2048 + 16 * n / 2**20)
