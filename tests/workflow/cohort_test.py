"""The cohort workflow (workflow/Snakefile) on three scans, two phantoms and a broken file, with
Debian's Snakemake: two ok rows and a failed row with the error, Snakemake's exit 0 (every job
done; the failure is the scan's, recorded); a rerun does no work; a run interrupted (SIGINT, as
Ctrl-C) after its first scan is finished by the next one without redoing that scan; the Slurm
profile's dry run plans one Slurm job per scan with the memory from its grid; a CSV list plans the
same, and a CSV row without a path stops the workflow.
Usage: cohort_test.py HEARTMESH_BINARY  (CTest: Cohort.SnakemakeWorkflow)"""
import csv
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

if shutil.which("snakemake") is None:
    print("SKIPPED: snakemake is not installed (scripts/install-deps.sh installs Debian's)")
    sys.exit(77)
HEARTMESH = os.path.abspath(sys.argv[1])
REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SNAKEFILE = os.path.join(REPO, "workflow", "Snakefile")
ARGS = "args='--lattice 3 --formats vtu'"
failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        failures.append(what)


def snakemake(out, scans, *extra, wait=True):
    cmd = ["snakemake", "-s", SNAKEFILE, "--cores", "2", "--config", "scans=" + scans, "out=" + out,
           "heartmesh=" + HEARTMESH, ARGS] + list(extra)
    if not wait:
        return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                start_new_session=True)
    return subprocess.run(cmd, capture_output=True, text=True)


def rows(out):
    with open(os.path.join(out, "cohort.csv"), newline="") as f:
        return {r["scan"]: r for r in csv.DictReader(f)}


tmp = tempfile.mkdtemp(prefix="heartmesh-cohort-")
try:
    scans = os.path.join(tmp, "scans")
    os.makedirs(scans)
    for name, seed in (("phantom_a", "1"), ("phantom_b", "2")):
        subprocess.run([HEARTMESH, "-q", "phantom", "--size", "small", "--seed", seed, "-o",
                        os.path.join(scans, name + ".nii.gz")], check=True)
    with open(os.path.join(scans, "broken.nii.gz"), "w") as f:
        f.write("not a volume")

    # 1. The cohort: two ok rows, one failed row naming the error; the page links each report.
    out = os.path.join(tmp, "out")
    r = snakemake(out, scans)
    check(r.returncode == 0, "snakemake exits 0 when every scan was processed (exit %d)\n%s" % (r.returncode, r.stdout[-3000:] + r.stderr[-3000:]))
    t = rows(out)
    check(sorted(t) == ["broken", "phantom_a", "phantom_b"], "one row per scan: %s" % sorted(t))
    for s in ("phantom_a", "phantom_b"):
        check(t[s]["status"] == "ok", "%s ok: %s %s" % (s, t[s]["status"], t[s]["message"]))
        check(float(t[s]["LV_ml"]) > 50 and float(t[s]["wall_min_dihedral_deg"]) > 10, "%s has volumes and quality" % s)
        check(os.path.exists(os.path.join(out, t[s]["report"])), "%s report exists" % s)
    check(t["broken"]["status"] == "failed" and "corrupt header" in t["broken"]["message"],
          "the broken file's row is failed with the error: %s" % t["broken"]["message"])
    page = open(os.path.join(out, "cohort.html")).read()
    check('href="phantom_a/report.html"' in page and "3 scans: 2 ok, 0 warning, 1 failed." in page,
          "cohort.html counts the statuses and links each report")
    check("http" not in page, "cohort.html loads nothing from the network")

    # 2. A rerun does no work.
    stamps = {f: os.path.getmtime(os.path.join(out, "status", f)) for f in os.listdir(os.path.join(out, "status"))}
    r = snakemake(out, scans)
    check(r.returncode == 0 and "Nothing to be done" in r.stdout + r.stderr, "a rerun does no work")
    check(stamps == {f: os.path.getmtime(os.path.join(out, "status", f)) for f in stamps}, "no status rewritten")

    # 3. Interrupted after its first scan (one job at a time), then rerun: the rest is finished.
    out2 = os.path.join(tmp, "out2")
    p = snakemake(out2, scans, "--cores", "1", wait=False)
    status_dir = os.path.join(out2, "status")
    deadline = time.monotonic() + 600
    while time.monotonic() < deadline and not (os.path.isdir(status_dir) and os.listdir(status_dir)):
        time.sleep(0.2)
    first = sorted(os.listdir(status_dir)) if os.path.isdir(status_dir) else []
    time.sleep(1.0)  # the second scan's run has started
    os.killpg(p.pid, signal.SIGINT)
    p.wait(timeout=120)
    done = sorted(os.listdir(status_dir))
    check(len(first) >= 1 and len(done) < 3 and not os.path.exists(os.path.join(out2, "cohort.csv")),
          "the interrupted run stopped part-way (%s done)" % done)
    for f in done:
        print("  done before the interruption: %s %s" % (f, open(os.path.join(status_dir, f)).read().replace("\n", " ")))
    check(all('"failed"' not in open(os.path.join(status_dir, f)).read() or f == "broken.json" for f in done),
          "an interrupted scan is not recorded as failed")
    stamp = {f: os.path.getmtime(os.path.join(status_dir, f)) for f in done}
    r = snakemake(out2, scans, "--rerun-incomplete")
    check(r.returncode == 0, "the rerun after the interruption succeeds\n" + r.stdout[-3000:] + r.stderr[-3000:])
    check(sorted(rows(out2)) == ["broken", "phantom_a", "phantom_b"], "the rerun finished every scan")
    check(all(os.path.getmtime(os.path.join(status_dir, f)) == stamp[f] for f in stamp),
          "the scans done before the interruption were not redone")

    # 4. The Slurm profile, dry run: one job per scan, threads 2, memory from the scan's grid.
    out3 = os.path.join(tmp, "out3")
    r = snakemake(out3, scans, "--profile", os.path.join(REPO, "workflow", "profiles", "slurm"), "-n")
    text = r.stdout + r.stderr
    check(r.returncode == 0, "the Slurm profile's dry run succeeds\n" + text[-3000:])
    sys.path.insert(0, os.path.join(REPO, "workflow", "scripts"))
    from cohort_scans import memory_mb
    mem = memory_mb(os.path.join(scans, "phantom_a.nii.gz"))
    check(text.count("rule scan:") == 3 and "mem_mb=%d" % mem in text and "threads: 2" in text and mem > 2048,
          "the dry run plans three scan jobs with 2 threads and the memory from the grid (%d MB)" % mem)

    # 5. A CSV list (paths relative to it) plans the same three jobs; a row without a path is
    # refused by the workflow itself (non-zero, naming the file).
    with open(os.path.join(tmp, "cohort.csv"), "w") as f:
        f.write("id,path\nA,scans/phantom_a.nii.gz\nB,scans/phantom_b.nii.gz\nbad,scans/broken.nii.gz\n")
    r = snakemake(os.path.join(tmp, "out4"), os.path.join(tmp, "cohort.csv"), "-n")
    check(r.returncode == 0 and (r.stdout + r.stderr).count("rule scan:") == 3, "a CSV list plans one job per row")
    with open(os.path.join(tmp, "bad.csv"), "w") as f:
        f.write("id,path\nA,\n")
    r = snakemake(os.path.join(tmp, "out5"), os.path.join(tmp, "bad.csv"), "-n")
    check(r.returncode != 0 and "every row needs an id and a path" in r.stdout + r.stderr,
          "a CSV row without a path stops the workflow with its reason")
finally:
    shutil.rmtree(tmp, ignore_errors=True)

print("%d failure(s)" % len(failures))
sys.exit(1 if failures else 0)
