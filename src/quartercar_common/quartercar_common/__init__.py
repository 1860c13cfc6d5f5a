"""The loop's topic contract, QoS and the start-up/shutdown support shared by every quartercar node."""

__version__ = "0.1.0"  # the product's: `quartercar --version`, every recording's quartercar.version
