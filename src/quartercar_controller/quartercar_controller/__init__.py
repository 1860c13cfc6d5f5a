"""Suspension actuator controllers (PID, passive, skyhook/groundhook/hybrid, LQR): a ROS-free core of
one interface, and one generic rclpy node that hosts any of them."""
