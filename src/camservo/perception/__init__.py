"""Detector and orientation estimator together: one RobotPose per frame."""
