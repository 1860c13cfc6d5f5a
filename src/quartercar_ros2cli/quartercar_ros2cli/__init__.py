"""The `ros2` command where ros2cli is not installed: run, node, topic, param, interface and bag verbs.

`main` is the console script; `command` builds the parser from the verb modules (`verb/<group>/<verb>.py`,
each parsing its arguments and printing); `api/` holds the small helpers over rclpy they share.
"""
