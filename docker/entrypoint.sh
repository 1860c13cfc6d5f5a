#!/bin/sh
# System ROS, the pip venv and the workspace overlay, then the given command.
set -e
. /opt/ros/jazzy/setup.sh
. /opt/quartercar-venv/bin/activate
. /ws/install/setup.sh
# robot_state_publisher takes its URDF from its robot_description parameter, not from a topic: with
# QUARTERCAR_URDF_PARAMS set, wait for the plant's latched /robot_description and write it there as a params file.
if [ -n "$QUARTERCAR_URDF_PARAMS" ]; then
    quartercar urdf --topic --timeout 120 --params-file "$QUARTERCAR_URDF_PARAMS"
fi
exec "$@"
