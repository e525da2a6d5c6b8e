"""Several robots in one picture: which track is which robot, and each its own task."""
