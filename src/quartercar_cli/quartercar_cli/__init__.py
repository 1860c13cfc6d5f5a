"""The quartercar command line (simulate, study, metrics, loop) and a ros2 subset where ros2cli is absent."""
__version__ = "0.1.0"
