"""The fuzz suite's figures (tests/fuzz, hypothesis), when the suite exists.

The suite runs as `python -m pytest tests/fuzz -q -p no:cacheprovider
--hypothesis-show-statistics`. The examples it tried are read from hypothesis's
statistics ("N passing, M failing, and K invalid test cases", or in older
hypothesis "N passing examples, M failing examples, K invalid examples"). The other
figures only the suite itself can tell: if it writes a JSON object to the file named by
$CAMSERVO_FUZZ_REPORT with any of the keys "cases", "tracebacks", "http_5xx", "hangs",
those are taken as they are. Without the suite every figure is null.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

from benchmarks.reliability_parts.procs import REPO, child_env

SUITE = REPO / "tests" / "fuzz"
REPORT_ENV = "CAMSERVO_FUZZ_REPORT"
EXAMPLES = re.compile(r"(\d+) passing(?: examples?)?, (\d+) failing")
KEYS = {
    "cases": "fuzz_cases",
    "tracebacks": "fuzz_tracebacks",
    "http_5xx": "http_5xx",
    "hangs": "hangs",
}


def examples_tried(output: str) -> int | None:
    """The examples hypothesis's statistics count (passing and failing), None if none."""
    found = EXAMPLES.findall(output)
    return sum(int(p) + int(f) for p, f in found) if found else None


def run_fuzz(work: Path, timeout_s: float | None) -> dict:
    """The four figures and how they were got; timeout_s None: the suite is not run."""
    out: dict = {key: None for key in KEYS.values()}
    if not SUITE.is_dir():
        out["fuzz_note"] = "tests/fuzz does not exist yet: no fuzz figures"
        return out
    if timeout_s is None:
        out["fuzz_note"] = "not run on this profile"
        return out
    report = work / "fuzz_report.json"
    report.unlink(missing_ok=True)
    argv = [sys.executable, "-m", "pytest", str(SUITE), "-q", "-p", "no:cacheprovider"]
    argv.append("--hypothesis-show-statistics")
    try:
        done = subprocess.run(
            argv,
            cwd=REPO,
            env=child_env(**{REPORT_ENV: str(report)}),
            capture_output=True,
            text=True,
            timeout=timeout_s,
        )
    except subprocess.TimeoutExpired:
        out["fuzz_note"] = f"the fuzz suite ran past {timeout_s:g} s"
        return out
    (work / "fuzz_output.txt").write_text(done.stdout + done.stderr)
    out["fuzz_cases"] = examples_tried(done.stdout)
    if report.is_file():
        told = json.loads(report.read_text())
        out.update({KEYS[k]: v for k, v in told.items() if k in KEYS})
    out["fuzz_exit_code"] = done.returncode
    out["fuzz_note"] = f"tests/fuzz ran: exit {done.returncode}"
    return out
