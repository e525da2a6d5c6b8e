"""camservo's benchmarks: one harness (`python -m benchmarks list|run`) over the scripts.

Each module here is one benchmark, runnable alone as `python -m benchmarks.NAME`;
benchmarks/registry.py says what each reads and writes and the order they depend on.
"""
