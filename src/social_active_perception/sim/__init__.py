"""sim core (ROS-free)."""
