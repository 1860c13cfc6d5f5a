#!/bin/sh
# System ROS, the pip venv and the workspace overlay, then the given command.
set -e
. /opt/ros/jazzy/setup.sh
. /opt/quartercar-venv/bin/activate
. /ws/install/setup.sh
exec "$@"
