"""perception core (ROS-free)."""
