"""Geofenced wandering: the robot labels its own heading by driving around inside a polygon."""
