"""TEST ONLY: the simulator's truth and a perception reading it (benchmarks.sim_truth)."""

from benchmarks.sim_truth import SimTruth, TruthPerception

__all__ = ["SimTruth", "TruthPerception"]
