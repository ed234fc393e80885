"""learning core (ROS-free)."""
