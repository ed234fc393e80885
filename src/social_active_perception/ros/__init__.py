"""Pure conversion functions between ROS messages and the numpy core (imports rospy message types only)."""
