"""`ros2 node` verbs."""
