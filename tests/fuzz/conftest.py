"""The fuzz suite's count of cases: printed at the end of the run, and written as JSON
to the file named by $CAMSERVO_FUZZ_SUMMARY (or $CAMSERVO_FUZZ_REPORT) when set.

The JSON (schema camservo.fuzz_summary, version 1):
  cases       every case the tests ran (hypothesis's examples, shrinking included)
  tracebacks  tests whose failing case raised something other than a designed user error
  http_5xx    tests whose failing case got an HTTP 5xx
  hangs       tests whose failing case ran past the deadline or the hang limit
  broken      tests whose failing case broke another assertion on the outcome
  failed      tests that failed, all kinds; xfailed: those expected to fail that did
  seconds     wall time of the tests' calls
  tests       per test id: {"cases", "outcome", "seconds", "failure": kind or null}
"""

from __future__ import annotations

import time

import pytest

from fuzz import kit

_results: dict[str, dict] = {}


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_call(item):
    kit.current["test"] = item.nodeid
    t0 = time.monotonic()
    yield
    _results.setdefault(item.nodeid, {})["seconds"] = round(time.monotonic() - t0, 3)


def pytest_runtest_logreport(report):
    if report.when != "call" and not (report.failed or report.skipped):
        return
    entry = _results.setdefault(report.nodeid, {})
    if hasattr(report, "wasxfail"):
        entry["outcome"] = "xfailed" if report.skipped else "xpassed"
    elif report.when == "call" or report.outcome != "passed":
        entry["outcome"] = report.outcome
    if report.failed:
        text = str(report.longrepr)
        kind = kit.FAILURE.get(report.nodeid, "tracebacks")
        entry["failure"] = "hangs" if "DeadlineExceeded" in text else kind


def summary() -> dict:
    tests = {
        nodeid: {
            "cases": kit.CASES.get(nodeid, 0),
            "outcome": entry.get("outcome", "passed"),
            "seconds": entry.get("seconds", 0.0),
            "failure": entry.get("failure"),
        }
        for nodeid, entry in sorted(_results.items())
    }
    return kit.totals(tests)


def pytest_sessionfinish(session):
    """An xdist worker hands its entries to the controller, which reports them all
    (tests/conftest.py): a worker's own terminal summary is never shown."""
    out = getattr(session.config, "workeroutput", None)
    if out is not None and _results:
        out["camservo_fuzz"] = summary()["tests"]


def pytest_terminal_summary(terminalreporter):
    # An xdist controller hears every test's report, fuzz or not: its workers' count it.
    controller = terminalreporter.config.pluginmanager.getplugin("dsession") is not None
    if _results and not controller:
        kit.report(terminalreporter, summary())


@pytest.fixture(scope="session")
def fuzz_dir(tmp_path_factory):
    """One folder for the whole run: every case overwrites the files it writes there
    (hypothesis runs many cases per test, a function-scoped tmp_path would be shared)."""
    return tmp_path_factory.mktemp("fuzz")
