#!/usr/bin/env python3
"""One row of bench/variants.sh's table: a variant's per-compartment Dice against its truth.

Cells: the Dice; "absent" where the variant removed the compartment and the model has none
("unenh" where the model reports it not enhanced);
"FOUND" where it removed it and the model named one anyway; "-" where the truth does not judge it
(the real CT's references hold AO and PA only). A trailing "!" marks a compartment named wrongly
(less than half of it inside its true counterpart), "*" a Dice below the variant's bound.
A variant that must be refused (variant.json "refused") passes when the run failed with an
error line holding that text.
Usage: variant_row.py NAME VARIANT_JSON EVAL_JSON SUMMARY_JSON TIME_FILE EXIT_CODE [STDERR_FILE]
"""
import json
import os
import sys

NAMES = ["LV", "RV", "LA", "RA", "AO", "PA"]


def load(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def main():
    name, variant_path, eval_path, summary_path, time_path, rc = sys.argv[1:7]
    stderr_path = sys.argv[7] if len(sys.argv) > 7 else ""
    variant = load(variant_path) or {}
    if variant.get("refused"):
        err = ""
        if stderr_path and os.path.exists(stderr_path):
            with open(stderr_path) as f:
                lines = f.read().strip().splitlines()
            err = lines[0] if lines else ""
        ok = rc != "0" and variant["refused"] in err
        print("%-18s %s exit %s: %s" % (name, "refused" if ok else "FAIL not refused;", rc, err))
        return
    ev = load(eval_path)
    summary = load(summary_path) or {}
    status = {n: c.get("status") for n, c in
              summary.get("plausibility", {}).get("compartments", {}).items()}
    cells = []
    failed = 0
    for n in NAMES:
        if ev is None:
            cells.append("?")
            continue
        c = ev["compartments"].get(n)
        mark = "!" if n in ev["misnamed"] else ""
        if n in variant.get("absent", []):
            ours = c["ours_voxels"] if c else 0
            cell = ("unenh" if status.get(n) == "not enhanced" else "absent") if ours == 0 else "FOUND"
        elif c is None or not c["in_reference"]:
            cell = "-" if not c or c["ours_voxels"] == 0 else "extra"
        else:
            cell = "%.3f" % c["dice"]
            if c["dice"] < variant.get("min_dice", 0.9):
                cell += "*"
        if cell in ("FOUND", "extra") or mark or cell.endswith("*"):
            failed += 1
        cells.append(cell + mark)
    seconds, gb = "?", "?"
    if os.path.exists(time_path):
        with open(time_path) as f:
            parts = f.read().split()
        if len(parts) >= 2:
            seconds, gb = parts[-2], "%.2f" % (int(parts[-1]) / 1024 / 1024)
    warnings = list(summary.get("input", {}).get("notes", []))
    warnings += summary.get("warnings", [])
    for section in summary.values():
        if isinstance(section, dict):
            warnings += section.get("warnings", [])
    note = ("exit %s; " % rc if rc != "0" else "") + "; ".join(warnings)
    print("%-18s %6s %6s %6s %6s %6s %6s %6s %7s  %s%s" % (
        name, *cells, seconds, gb, "FAIL " if failed else "", note))


if __name__ == "__main__":
    main()
