"""evaluation core (ROS-free)."""
