"""Input and output: the interfaces to cameras and robots, and session recordings."""
