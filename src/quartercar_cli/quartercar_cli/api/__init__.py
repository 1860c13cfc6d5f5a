"""Importable logic behind the quartercar and ros2 commands (the verbs stay thin)."""
