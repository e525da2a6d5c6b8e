"""One way to open an ONNX Runtime session on the CPU, for the detector and the heading net.

ONNX Runtime's intra-op threads spin-wait between runs by default. In the control loop
that busy-waiting takes the cores from everything else that shares them (the camera's
decoder, the GUI's live view, a browser on the same machine), so spinning is off. On the
2-core machine it made the loop slower, not faster: benchmarks/latency.py's p99 went from
37.7 to 24.2 ms and benchmarks/gui_viewer.py's loop with a viewer from 21-25 to 30 /s.
A model run alone, back to back, is 10-25 % slower without spinning (a whole 640x480
frame 43 ms instead of 39), which only offline whole-frame work notices.
"""

from __future__ import annotations

from pathlib import Path

from camservo.errors import CamservoError


def cpu_session(path: Path, what: str, threads: int = 0):
    """An InferenceSession on path; a one-line CamservoError naming `what` if it is unusable.

    threads 0 lets ONNX Runtime pick (one per physical core).
    """
    import onnxruntime as ort

    path = Path(path)
    if not path.is_file():
        raise CamservoError(f"{what} {str(path)!r} does not exist")
    options = ort.SessionOptions()
    options.intra_op_num_threads = threads
    options.add_session_config_entry("session.intra_op.allow_spinning", "0")
    try:
        return ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
    except Exception as err:
        raise CamservoError(f"{what} {str(path)!r} is not a usable ONNX model") from err
