"""2-DOF quarter-car plant: exact discretization and the 1 kHz plant node."""
