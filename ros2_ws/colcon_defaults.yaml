# colcon reads this when COLCON_DEFAULTS_FILE points here (the Makefile does) or when run from ros2_ws/.
build:
  base-paths: ["../src"]
list:
  base-paths: ["../src"]
test:
  base-paths: ["../src"]
