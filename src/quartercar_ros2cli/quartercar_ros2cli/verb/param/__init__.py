"""`ros2 param` verbs."""
