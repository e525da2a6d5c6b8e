import os
import signal
import subprocess
import sys

import pytest

from camservo.interrupt import interrupt_on_signals, stop_on_signals, stopping


def test_first_ctrl_c_requests_a_stop_second_interrupts():
    with stop_on_signals() as stop:
        os.kill(os.getpid(), signal.SIGINT)
        assert stop.requested
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)


def test_sigterm_requests_a_stop_and_handlers_are_restored():
    before = signal.getsignal(signal.SIGTERM)
    with stop_on_signals() as stop:
        os.kill(os.getpid(), signal.SIGTERM)
        assert stop.requested
    assert signal.getsignal(signal.SIGTERM) is before


@pytest.mark.parametrize("name", ["SIGINT", "SIGTERM", "SIGHUP"])
def test_each_stop_signal_requests_a_stop_and_marks_the_process_stopping(name):
    sig = getattr(signal, name)
    before = signal.getsignal(sig)
    assert not stopping()
    with stop_on_signals() as stop:
        assert not stopping()
        os.kill(os.getpid(), sig)
        assert stop.requested and stopping()
    assert not stopping()
    assert signal.getsignal(sig) is before


WHOLE_COMMAND = """
import time
from camservo.interrupt import interrupt_on_signals
with interrupt_on_signals():
    try:
        print("ready", flush=True)
        time.sleep(30)
    finally:
        print("cleaned up", flush=True)
"""


@pytest.mark.parametrize("name", ["SIGTERM", "SIGHUP"])
def test_outside_a_loop_sigterm_and_sighup_unwind_as_ctrl_c_does(name):
    proc = subprocess.Popen(
        [sys.executable, "-c", WHOLE_COMMAND], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    assert proc.stdout.readline() == b"ready\n"
    proc.send_signal(getattr(signal, name))
    out, err = proc.communicate(timeout=10)
    assert out == b"cleaned up\n"  # the finally ran: a robot link there would send zero
    assert b"KeyboardInterrupt" in err


def test_a_second_sigterm_cannot_cut_the_cleanup_short():
    with pytest.raises(KeyboardInterrupt), interrupt_on_signals():
        try:
            os.kill(os.getpid(), signal.SIGTERM)
        finally:
            os.kill(os.getpid(), signal.SIGTERM)  # ignored: the cleanup goes on
            cleaned = True
    assert cleaned
