"""The robot side, for robots without ROS 2: Zenoh cmd_vel in, a pluggable driver out."""
