#!/usr/bin/env python3
"""Compares two heartmesh output directories file by file.

Usage: compare_runs.py DIR_A DIR_B
       compare_runs.py --manifest DIR > manifest.json   (digests of the normalised files)
       compare_runs.py DIR manifest.json                (DIR against a manifest)

Every file must be byte-identical, except the figures that measure the run rather than the
model: in summary*.json the stage timings, the flow's seconds and the peak memory are dropped
before comparing; in report.html the seconds-per-stage plot and those figures in the embedded
summary are blanked. Prints one line per difference and exits 1 if there is any, 0 otherwise.
"""
import hashlib
import html
import json
import os
import re
import sys

# Keys whose values are seconds or megabytes of this run, wherever they appear in the summary.
RUN_KEYS = ("timings", "peak_memory_mb", "seconds")
# The same figures as they appear in the report's embedded summary text.
RUN_NUMBER = re.compile(
    r'("(?:surface|flow|curate|segment|offset|mesh|report|total|delaunay|manifolds|peak_memory_mb)": )'
    r"-?[0-9][0-9.e+-]*")
TIMING_SVG = re.compile(r'<svg id="plot_timing".*?</svg>', re.S)
PRE = re.compile(r"<pre>(.*?)</pre>", re.S)


def drop_run_keys(j):
    if isinstance(j, dict):
        return {k: drop_run_keys(v) for k, v in j.items() if k not in RUN_KEYS}
    if isinstance(j, list):
        return [drop_run_keys(v) for v in j]
    return j


def normalise_report(text):
    text = TIMING_SVG.sub("<svg id=\"plot_timing\"/>", text)
    pre = PRE.search(text)
    if not pre:
        return text, ""
    dump = RUN_NUMBER.sub(r"\g<1>0", html.unescape(pre.group(1)))
    return text[: pre.start()] + text[pre.end():], dump


def same(a, b, name):
    """True when files a and b hold the same model."""
    if name.startswith("summary") and name.endswith(".json"):
        return drop_run_keys(json.load(open(a))) == drop_run_keys(json.load(open(b)))
    if name == "report.html":
        ta, da = normalise_report(open(a, encoding="utf-8").read())
        tb, db = normalise_report(open(b, encoding="utf-8").read())
        # The embedded summary is cut at a fixed length: numbers of other widths move its end.
        n = max(0, min(len(da), len(db)) - 40)
        for x, y in ((ta, tb), (da[:n], db[:n])):
            if x != y:
                i = next((i for i in range(min(len(x), len(y))) if x[i] != y[i]), min(len(x), len(y)))
                print("report.html: first difference at %d: %r | %r" % (i, x[max(0, i - 60):i + 60], y[max(0, i - 60):i + 60]))
                return False
        return True
    return digest(a) == digest(b)


def digest(p):
    h = hashlib.sha256()
    with open(p, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def files(d):
    out = set()
    for root, _, names in os.walk(d):
        for n in names:
            out.add(os.path.relpath(os.path.join(root, n), d))
    return out


def normalised_digest(p, name):
    """A digest of what same() compares (the report's embedded summary left out: summary.json
    holds it)."""
    if name.startswith("summary") and name.endswith(".json"):
        return hashlib.sha256(json.dumps(drop_run_keys(json.load(open(p))), sort_keys=True).encode()).hexdigest()
    if name == "report.html":
        return hashlib.sha256(normalise_report(open(p, encoding="utf-8").read())[0].encode()).hexdigest()
    return digest(p)


def manifest(d):
    return {n: normalised_digest(os.path.join(d, n), os.path.basename(n)) for n in sorted(files(d))}


def against_manifest(d, m):
    have = manifest(d)
    bad = 0
    for n in sorted(set(have) | set(m)):
        if n not in have or n not in m:
            print("only in %s: %s" % (d if n in have else "the manifest", n))
            bad += 1
        elif have[n] != m[n]:
            print("differs: %s" % n)
            bad += 1
    print("%d files compared, %d differences" % (len(set(have) & set(m)), bad))
    return bad


def main():
    if len(sys.argv) == 3 and sys.argv[1] == "--manifest":
        json.dump(manifest(sys.argv[2]), sys.stdout, indent=1, sort_keys=True)
        return
    if len(sys.argv) != 3:
        sys.exit("usage: compare_runs.py DIR_A DIR_B | --manifest DIR | DIR MANIFEST.json")
    a, b = sys.argv[1], sys.argv[2]
    if os.path.isfile(b):
        sys.exit(1 if against_manifest(a, json.load(open(b))) else 0)
    fa, fb = files(a), files(b)
    bad = 0
    for n in sorted(fa - fb):
        print("only in %s: %s" % (a, n))
        bad += 1
    for n in sorted(fb - fa):
        print("only in %s: %s" % (b, n))
        bad += 1
    for n in sorted(fa & fb):
        if not same(os.path.join(a, n), os.path.join(b, n), os.path.basename(n)):
            print("differs: %s" % n)
            bad += 1
    print("%d files compared, %d differences" % (len(fa & fb), bad))
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
