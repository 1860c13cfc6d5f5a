"""`ros2 bag` verbs."""
