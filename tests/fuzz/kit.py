"""What the fuzz tests share: the hypothesis profile, the per-case hang limit and
counter, the check that an error is a designed one-line user error, and strategies.

Each fuzz test is `@fuzz(n)` over `@given(...)`: n examples (times $CAMSERVO_FUZZ_SCALE,
for a longer run: CAMSERVO_FUZZ_SCALE=10 tries ten times as many), derandomized so that
CI tries the same cases every run (hypothesis derives them from the test's own source: a
test edited tries other cases). Every case runs under a hang limit and is counted; the
kind of a failing case (traceback, http_5xx, hang, broken: an assertion on the outcome)
is kept for the run's summary (conftest.py). No health check is suppressed.
"""

from __future__ import annotations

import contextlib
import copy
import functools
import json
import math
import os
import signal
from collections import Counter
from datetime import timedelta
from pathlib import Path

from hypothesis import event, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from camservo.errors import CamservoError

PROFILE = "camservo-fuzz"
# A case that runs past DEADLINE is a failure (hypothesis's deadline); one that runs past
# HANG_S is stopped there, so that a hang costs the run seconds, not the CI job.
DEADLINE = timedelta(seconds=5)
HANG_S = 10.0
SCALE = float(os.environ.get("CAMSERVO_FUZZ_SCALE", "1"))

settings.register_profile(
    PROFILE,
    derandomize=True,  # the same cases every run: a CI failure reproduces
    database=None,  # nothing written under .hypothesis/
    deadline=DEADLINE,
    print_blob=False,
)
BASE = settings.get_profile(PROFILE)

# --- the run's summary (conftest.py counts; tests/conftest.py gathers xdist workers) ----

SUMMARY_ENVS = ("CAMSERVO_FUZZ_SUMMARY", "CAMSERVO_FUZZ_REPORT")
KINDS = ("tracebacks", "http_5xx", "hangs", "broken")


def totals(tests: dict[str, dict]) -> dict:
    """The summary of these tests' entries (one process's, or every xdist worker's)."""
    failures = [t["failure"] for t in tests.values() if t["outcome"] == "failed"]
    return {
        "schema": "camservo.fuzz_summary",
        "version": 1,
        "cases": sum(t["cases"] for t in tests.values()),
        **{kind: failures.count(kind) for kind in KINDS},
        "failed": len(failures),
        "xfailed": sum(t["outcome"] == "xfailed" for t in tests.values()),
        "seconds": round(sum(t["seconds"] for t in tests.values()), 3),
        "tests": dict(sorted(tests.items())),
    }


def report(terminalreporter, done: dict) -> None:
    terminalreporter.write_line(
        f"camservo fuzz: {done['cases']} cases in {len(done['tests'])} tests, "
        f"{done['failed']} failed ({', '.join(f'{k} {done[k]}' for k in KINDS)}), "
        f"{done['seconds']:.1f} s"
    )
    for env in SUMMARY_ENVS:
        if os.environ.get(env):
            path = Path(os.environ[env])
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(done, indent=1) + "\n")


# --- counting, kinds of failure, the hang limit ------------------------------------------

CASES: Counter[str] = Counter()
FAILURE: dict[str, str] = {}
current = {"test": "?"}


class Hang(BaseException):
    """A case that ran past HANG_S. Not an Exception: hypothesis does not shrink it (each
    try would cost HANG_S), it ends the test at once with the case in its message."""


class Http5xxError(AssertionError):
    """An HTTP request answered with a 5xx."""


def kind_of(err: BaseException) -> str:
    if isinstance(err, Hang):
        return "hangs"
    if isinstance(err, Http5xxError):
        return "http_5xx"
    if isinstance(err, AssertionError):
        return "broken"
    return "tracebacks"


@contextlib.contextmanager
def hang_limit(seconds: float = HANG_S):
    """Raise Hang in a case that runs past `seconds`, even if the code under test catches
    the first one (`except Exception` in a library would swallow it)."""
    fired = []

    def on_alarm(signum, frame):
        fired.append(True)
        raise Hang(f"the case ran past {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    if fired:
        raise Hang(f"the case ran past {seconds:g} s")


def fuzz(max_examples: int, **overrides):
    """The fuzz profile with max_examples (scaled), over a test already under @given;
    every case is counted and runs under the hang limit."""

    def wrap(test):
        inner = test.hypothesis.inner_test

        @functools.wraps(inner)
        def counted(*args, **kwargs):
            CASES[current["test"]] += 1
            try:
                with hang_limit():
                    return inner(*args, **kwargs)
            except Hang as err:
                FAILURE[current["test"]] = kind_of(err)
                case = ", ".join(f"{k}={v!r}" for k, v in kwargs.items())
                raise Hang(f"{err}: {case[:2000]}") from None
            except BaseException as err:
                FAILURE[current["test"]] = kind_of(err)
                raise

        test.hypothesis.inner_test = counted
        n = max(1, round(max_examples * SCALE))
        chosen = settings(BASE, max_examples=n, **overrides)
        return chosen(test)

    return wrap


# --- the outcome of a call -----------------------------------------------------------------

USER_ERRORS = (CamservoError,)


def one_line(err: BaseException) -> str:
    text = str(err)
    assert text.strip(), f"{type(err).__name__} with no message"
    assert "\n" not in text and "Traceback" not in text, f"not one line: {text!r}"
    return text


def refused_or_done(call, *args, errors=USER_ERRORS, **kwargs):
    """call(*args, **kwargs): its result, or None when it refused the input with one of
    the designed user errors, in one line. Anything else it raises fails the case."""
    try:
        done = call(*args, **kwargs)
    except errors as err:
        one_line(err)
        event(f"{getattr(call, '__name__', 'call')}: refused")
        return None
    event(f"{getattr(call, '__name__', 'call')}: done")
    return done


def validated(model, data):
    """model.model_validate(data), or None for a ValidationError (the designed error of a
    schema built in code, not read from a file)."""
    try:
        return model.model_validate(data)
    except ValidationError:
        return None


# --- strategies -----------------------------------------------------------------------------

SPECIAL_NUMBERS = [
    0,
    -1,
    1,
    2,
    -0.0,
    0.5,
    1e-9,
    1e-300,
    5e-324,
    1e9,
    1e308,
    -1e308,
    2**31,
    2**32,
    2**53 + 1,
    2**63,
    2**64,
    -(2**63) - 1,
    10**30,
    math.nan,
    math.inf,
    -math.inf,
]
SPECIAL_TEXT = ["", " ", "0", "nan", "inf", "null", "\x00", "é", "\u202e", "../..", "x" * 300]

_scalars = st.one_of(
    st.sampled_from(SPECIAL_NUMBERS),
    st.sampled_from(SPECIAL_TEXT),
    st.none(),
    st.booleans(),
    st.integers(),
    st.floats(),
    st.text(max_size=12),
)


@st.composite
def scalars(draw):
    # Composite: hypothesis names a strategy by its repr in its statistics, and the
    # one_of's would list every special value.
    return draw(_scalars)


numbers = st.one_of(
    st.sampled_from(SPECIAL_NUMBERS), st.integers(-1000, 1000), st.floats(-1e4, 1e4), st.floats()
)
json_values = st.recursive(
    scalars(),
    lambda inner: (
        st.lists(inner, max_size=5) | st.dictionaries(st.text(max_size=8), inner, max_size=5)
    ),
    max_leaves=12,
)


def _paths(doc, here=()):
    """Every place in a JSON-like document: (path, value)."""
    yield here, doc
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _paths(v, (*here, k))
    elif isinstance(doc, list):
        for k, v in enumerate(doc):
            yield from _paths(v, (*here, k))


def _parent(doc, path):
    for step in path[:-1]:
        doc = doc[step]
    return doc


def _like(value):
    """A value to put in value's place: mostly one of its kind (a number for a number),
    so that many changed documents are still valid and reach the code that uses them."""
    if isinstance(value, bool):
        return st.one_of(st.booleans(), json_values)
    if isinstance(value, int | float):
        if not (math.isfinite(value) and abs(value) < 1e15):
            return st.one_of(numbers, json_values)
        centre = float(value)
        near = st.floats(centre - 50, centre + 50) | st.integers(int(value) - 50, int(value) + 50)
        return st.one_of(near, near, numbers, json_values)
    if isinstance(value, str):
        return st.one_of(st.sampled_from(SPECIAL_TEXT), st.text(max_size=20), json_values)
    if isinstance(value, list) and value:
        return st.one_of(
            st.permutations(value).map(list),
            st.lists(st.sampled_from(value), max_size=len(value) + 3),
            json_values,
        )
    return json_values


@st.composite
def mutated(draw, doc, max_changes: int = 3):
    """A copy of a valid document with 1..max_changes changes: a value replaced (by an
    odd number, text, a container...), a key or item removed, or a key added."""
    doc = copy.deepcopy(doc)
    for _ in range(draw(st.integers(1, max_changes))):
        places = [p for p, _ in _paths(doc) if p]
        if not places:
            return draw(json_values)
        path = draw(st.sampled_from(places))
        parent, last = _parent(doc, path), path[-1]
        action = draw(st.sampled_from(["replace", "replace", "replace", "remove", "add"]))
        if action == "replace":
            parent[last] = draw(_like(parent[last]))
        elif action == "remove":
            del parent[last]
        elif isinstance(parent, dict):
            parent[draw(st.text(max_size=10))] = draw(json_values)
        else:
            parent.insert(draw(st.integers(0, len(parent))), draw(json_values))
    return doc


@st.composite
def damaged_bytes(draw, data: bytes):
    """data with a few bytes flipped, cut, inserted or overwritten."""
    out = bytearray(data)
    for _ in range(draw(st.integers(1, 3))):
        n = len(out)
        action = draw(st.sampled_from(["flip", "flip", "truncate", "insert", "overwrite"]))
        at = draw(st.integers(0, max(0, n - 1)))
        if action == "flip" and n:
            out[at] ^= 1 << draw(st.integers(0, 7))
        elif action == "truncate":
            del out[at:]
        elif action == "insert":
            out[at:at] = draw(st.binary(min_size=1, max_size=16))
        elif n:
            chunk = draw(st.binary(min_size=1, max_size=64))
            out[at : at + len(chunk)] = chunk
    return bytes(out)


# --- a tiny spin deployment ------------------------------------------------------------------

SPIN_WH = (64, 48)
SPIN_FRAMES = 24
SPIN_SESSION = {
    "schema": "camservo.spins",
    "version": 1,
    "image_wh": list(SPIN_WH),
    "commanded_omega_radps": 1.5,
    "turns": 1,
    "spins": [
        {"first_frame": 2, "last_frame": 10, "t_first_s": 0.2, "t_last_s": 1.0},
        {"first_frame": 13, "last_frame": 22, "t_first_s": 1.3, "t_last_s": 2.2},
    ],
}
SPIN_ANNOTATIONS = {
    "schema": "camservo.spin_annotations",
    "version": 1,
    "image_wh": list(SPIN_WH),
    "spins": [
        {
            "first_frame": 2,
            "last_frame": 10,
            "first_box_xyxy_px": [10, 10, 22, 22],
            "last_box_xyxy_px": [11, 10, 23, 22],
        },
        {
            "first_frame": 13,
            "last_frame": 22,
            "first_box_xyxy_px": [40, 20, 52, 32],
            "last_box_xyxy_px": [40, 21, 52, 33],
        },
    ],
}


def write_spin_recording(path, frames: int = SPIN_FRAMES, wh=SPIN_WH, extras: bool = False):
    """A spin recording of `frames` frames 0.1 s apart: a dark box over noise; with
    extras, a command, a detection and a truth record per frame too."""
    import numpy as np

    from camservo.io.recording import Recorder
    from camservo.truth import GroundTruth
    from camservo.types import Box, Frame, Twist

    rng = np.random.default_rng(0)
    w, h = wh
    with Recorder(path) as rec:
        for i in range(frames):
            image = rng.integers(90, 140, (h, w, 3), dtype=np.uint8)
            u = 10 + (i * 2) % (w - 20)
            image[10:22, u : u + 12] = 20
            rec.write_frame(Frame(image, 0.1 * i, i))
            if extras:
                box = Box(u, 10, u + 12, 22)
                rec.write_command(0.1 * i, Twist(0.1, 1.5))
                rec.write_detection(0.1 * i, box if i % 3 else None, 0.9)
                rec.write_truth(GroundTruth(i, 0.1 * i, 1.0, 2.0, 0.3, 0.4, box, 1.0))
