"""The loop's topic contract, QoS and the start-up/shutdown support shared by every quartercar node."""
