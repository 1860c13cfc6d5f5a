"""`ros2 topic` verbs."""
