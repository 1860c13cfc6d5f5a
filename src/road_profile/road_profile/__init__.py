"""Roads: the interface and registry (roads.py), the built-in roads and the road node."""
