"""One scan of a cohort: runs heartmesh into its folder and always writes the status file
(workflow/Snakefile). Exit 0 whatever the run's outcome, so that the other scans go on; the
status says ok (exit 0), warning (exit 8: a partial or implausible model, docs/plausibility.md)
or failed (any other exit), with the line heartmesh gave for it."""
import argparse
import json
import os
import signal
import subprocess
import sys
import time

ap = argparse.ArgumentParser()
ap.add_argument("--heartmesh", required=True)
ap.add_argument("--threads", type=int, default=2)
ap.add_argument("--scan", required=True)
ap.add_argument("--run", required=True)
ap.add_argument("--status", required=True)
ap.add_argument("args", nargs="*")
a = ap.parse_args()

os.makedirs(a.run, exist_ok=True)
cmd = [a.heartmesh, "--threads", str(a.threads), "run", a.scan, "-o", a.run] + a.args
t0 = time.monotonic()


def interrupted(signum, frame):
    """Snakemake stopping the job (Ctrl-C, a cluster's time limit): no status, so that the scan is
    run again next time."""
    sys.exit(128 + signum)


for sig in (signal.SIGINT, signal.SIGTERM):
    signal.signal(sig, interrupted)
try:
    r = subprocess.run(cmd, capture_output=True, text=True)
    code, err = r.returncode, r.stderr
except OSError as e:
    code, err = 127, "heartmesh: error: cannot start %s: %s" % (a.heartmesh, e)
if code < 0:  # heartmesh killed by a signal: interrupted, not a result of the scan
    sys.exit(128 - code)
seconds = time.monotonic() - t0
with open(os.path.join(a.run, "heartmesh.log"), "w") as f:
    f.write(err)
lines = [l for l in err.splitlines() if l.strip()]
if code == 0:
    status, message = "ok", ""
elif code == 8:
    status = "warning"
    message = "; ".join(l.split("warning: ", 1)[-1] for l in lines if "warning:" in l)
else:
    status = "failed"
    errors = [l for l in lines if "error:" in l]
    message = (errors or lines or ["exit %d without a message" % code])[-1].split("error: ", 1)[-1]
status_json = {"scan": a.scan, "run": a.run, "status": status, "exit_code": code, "message": message,
               "seconds": round(seconds, 2)}
tmp = a.status + ".part"
with open(tmp, "w") as f:
    json.dump(status_json, f, indent=2)
os.replace(tmp, a.status)
print("%s: %s%s" % (os.path.basename(a.run), status, " (" + message + ")" if message else ""), file=sys.stderr)
