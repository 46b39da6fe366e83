"""The cohort's table and page (workflow/Snakefile): OUT/cohort.csv, one row per scan, and
OUT/cohort.html, the table with the compartments' volumes and the meshes' quality across the
cohort and a link to each run's report."""
import argparse
import csv
import html
import json
import os

COMPARTMENTS = ["LV", "RV", "LA", "RA", "AO", "PA"]
COLUMNS = (["scan", "status", "message", "seconds"] + ["%s_ml" % c for c in COMPARTMENTS]
           + ["%s_wall_mm" % c for c in COMPARTMENTS]
           + ["wall_tetrahedra", "wall_min_dihedral_deg", "wall_max_dihedral_deg",
              "blood_tetrahedra", "blood_min_dihedral_deg", "blood_max_dihedral_deg", "peak_memory_mb", "report"])

ap = argparse.ArgumentParser()
ap.add_argument("--out", required=True)
ap.add_argument("--csv", required=True)
ap.add_argument("--html", required=True)
ap.add_argument("status", nargs="+")
a = ap.parse_args()


def row_of(status_path):
    with open(status_path) as f:
        st = json.load(f)
    scan = os.path.splitext(os.path.basename(status_path))[0]
    row = {k: "" for k in COLUMNS}
    row.update(scan=scan, status=st["status"], message=st["message"], seconds="%.1f" % st["seconds"])
    summary_path = os.path.join(st["run"], "summary.json")
    if st["status"] == "failed" or not os.path.exists(summary_path):
        return row
    with open(summary_path) as f:
        s = json.load(f)
    comps = s.get("segmentation", {}).get("compartments", {})
    thick = s.get("offset", {}).get("thickness", {})
    for c in COMPARTMENTS:
        if isinstance(comps.get(c), dict) and "volume_ml" in comps[c]:
            row["%s_ml" % c] = "%.1f" % comps[c]["volume_ml"]
        if isinstance(thick.get(c), dict) and "mean_mm" in thick[c]:
            row["%s_wall_mm" % c] = "%.2f" % thick[c]["mean_mm"]
    for mesh in ("wall", "blood"):
        q = s.get("mesh", {}).get(mesh)
        if isinstance(q, dict):
            row["%s_tetrahedra" % mesh] = q.get("tetrahedra", "")
            row["%s_min_dihedral_deg" % mesh] = "%.2f" % q["min_dihedral_deg"]
            row["%s_max_dihedral_deg" % mesh] = "%.2f" % q["max_dihedral_deg"]
    if "peak_memory_mb" in s:
        row["peak_memory_mb"] = "%.0f" % s["peak_memory_mb"]
    report = os.path.join(st["run"], "report.html")
    if os.path.exists(report):
        row["report"] = os.path.relpath(report, a.out)
    return row


rows = sorted((row_of(p) for p in a.status), key=lambda r: r["scan"])


def write_atomically(path, text):
    tmp = path + ".part"
    with open(tmp, "w", newline="") as f:
        f.write(text)
    os.replace(tmp, path)


class Lines:
    def __init__(self):
        self.parts = []

    def write(self, s):
        self.parts.append(s)


buf = Lines()
w = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
w.writeheader()
w.writerows(rows)
write_atomically(a.csv, "".join(buf.parts))

# The page: counts, a strip plot per compartment (each scan a dot, its volume), the meshes'
# dihedral angle extremes per scan, then the table. Inline SVG: one file, no network.
COLOURS = {"ok": "#2a7", "warning": "#d90", "failed": "#c33"}


def strip(title, series, unit, lo_hi=None):
    """One row per series name, a dot per scan at its value (SVG)."""
    values = [v for _, pts in series for _, v in pts]
    if not values:
        return "<p>%s: no values.</p>" % html.escape(title)
    lo, hi = lo_hi or (0.0, max(values) * 1.1 or 1.0)
    width, left, row_h = 640, 90, 26
    height = 40 + row_h * len(series)
    x = lambda v: left + (width - left - 20) * (v - lo) / ((hi - lo) or 1.0)
    out = ['<svg width="%d" height="%d" role="img" aria-label="%s">' % (width, height, html.escape(title))]
    out.append('<text x="4" y="14" font-size="13" font-weight="bold">%s</text>' % html.escape(title))
    for i, (name, pts) in enumerate(series):
        y = 34 + i * row_h
        out.append('<text x="4" y="%d" font-size="12">%s</text>' % (y + 4, html.escape(name)))
        out.append('<line x1="%d" x2="%d" y1="%d" y2="%d" stroke="#ddd"/>' % (left, width - 20, y, y))
        for scan, v in pts:
            out.append('<circle cx="%.1f" cy="%d" r="4" fill="#36c" fill-opacity="0.7"><title>%s: %.3g %s</title></circle>'
                       % (x(v), y, html.escape(scan), v, unit))
    for t in range(5):
        v = lo + (hi - lo) * t / 4
        out.append('<text x="%.1f" y="%d" font-size="10" text-anchor="middle">%.3g</text>' % (x(v), height - 4, v))
    out.append("</svg>")
    return "\n".join(out)


def number(r, k):
    try:
        return float(r[k])
    except (TypeError, ValueError):
        return None


volumes = [(c, [(r["scan"], number(r, c + "_ml")) for r in rows if number(r, c + "_ml") is not None])
           for c in COMPARTMENTS]
quality = [("%s %s" % (m, e), [(r["scan"], number(r, "%s_%s_dihedral_deg" % (m, e))) for r in rows
                               if number(r, "%s_%s_dihedral_deg" % (m, e)) is not None])
           for m in ("wall", "blood") for e in ("min", "max")]
counts = {s: sum(r["status"] == s for r in rows) for s in COLOURS}
cells = []
for r in rows:
    tds = []
    for k in COLUMNS:
        v = html.escape(str(r[k]))
        if k == "report" and r[k]:
            v = '<a href="%s">report</a>' % html.escape(r[k])
        if k == "status":
            v = '<span style="color:%s;font-weight:bold">%s</span>' % (COLOURS.get(r[k], "#000"), v)
        tds.append("<td>%s</td>" % v)
    cells.append("<tr>%s</tr>" % "".join(tds))
page = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>heartmesh cohort</title>
<style>body{font-family:sans-serif;margin:1.5em}table{border-collapse:collapse;font-size:12px}
td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}th{background:#eee}</style></head>
<body><h1>heartmesh cohort</h1>
<p id="counts">%d scans: %d ok, %d warning, %d failed.</p>
%s
%s
<table id="cohort"><thead><tr>%s</tr></thead><tbody>
%s
</tbody></table>
<p>One row per scan (cohort.csv); volumes in mL, mean wall thickness in mm, dihedral angles in degrees.</p>
</body></html>
""" % (len(rows), counts["ok"], counts["warning"], counts["failed"],
       strip("Compartment volumes (mL)", volumes, "mL"),
       strip("Mesh dihedral angles (degrees)", quality, "deg", (0.0, 180.0)),
       "".join("<th>%s</th>" % html.escape(k) for k in COLUMNS), "\n".join(cells))
write_atomically(a.html, page)
