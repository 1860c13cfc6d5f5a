# quartercar on the official ROS 2 Jazzy image: system ROS (rclpy, messages) + colcon,
# and a venv for the pip-only dependencies (mcap, python-control, Dask for `quartercar sweep`, ...), pinned as in
# requirements.txt (tests/test_packaging.py checks that they agree).
# The image has Python 3.12 with PEP 668 and rosdep has no keys for mcap or control,
# so the venv is created with --system-site-packages to see the system's rclpy.
FROM ros:jazzy

RUN apt-get update && apt-get install -y --no-install-recommends \
        python3-venv python3-numpy python3-scipy python3-matplotlib python3-yaml \
        ros-jazzy-sensor-msgs ros-jazzy-rosgraph-msgs ros-jazzy-robot-state-publisher \
    && rm -rf /var/lib/apt/lists/*

RUN python3 -m venv --system-site-packages /opt/quartercar-venv \
    && /opt/quartercar-venv/bin/pip install --no-cache-dir \
        mcap==1.6.0 mcap-ros2-support==0.6.0 control==0.10.2 tqdm==4.70.1 markdown==3.11.3 \
        dask==2026.8.0 distributed==2026.8.0 cryptography==50.0.2 argcomplete==3.9.1 foxglove-sdk==0.30.3

WORKDIR /ws
COPY src/ src/
RUN . /opt/ros/jazzy/setup.sh && . /opt/quartercar-venv/bin/activate \
    && colcon build --base-paths src \
    && ! colcon list --base-paths src | grep -v 'ros.ament_python'

COPY docker/entrypoint.sh /entrypoint.sh
ENTRYPOINT ["/entrypoint.sh"]
CMD ["ros2", "run", "quartercar_plant", "plant_node"]
