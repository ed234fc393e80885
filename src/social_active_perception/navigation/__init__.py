"""navigation core (ROS-free)."""
