"""`ros2 interface` verbs."""
