"""policy core (ROS-free)."""
