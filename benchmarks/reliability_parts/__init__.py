"""The parts of benchmarks/reliability.py: its child processes, the camera relay, the
robot-side monitor, the faults, the measures and the SIGTERM checks (a package, so that
the harness does not take its modules for benchmarks of their own)."""
