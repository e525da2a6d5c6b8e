"""Parts of benchmarks/footage.py."""
