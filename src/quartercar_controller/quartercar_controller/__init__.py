"""Suspension actuator controllers (PID, passive) as rclpy nodes over a ROS-free core."""
