"""Spinning on the spot: the spin recording, the operator's boxes, interpolated labels."""
