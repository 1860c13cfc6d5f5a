# One service per node, in lockstep on one ROS domain; host networking so that
# Fast DDS discovery works as on one machine. Build: docker compose -f docker/compose.yaml build
x-node: &node
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: quartercar:jazzy
  network_mode: host
  ipc: host
  environment: &environment
    ROS_DOMAIN_ID: "42"
    ROS_AUTOMATIC_DISCOVERY_RANGE: LOCALHOST

# robot_state_publisher for RViz: the entrypoint waits for the plant's /robot_description and writes it to
# QUARTERCAR_URDF_PARAMS, the params file of its robot_description parameter. It reads one joint_states topic, so a
# second one moves the road links; each republishes the URDF under its own name (the plant's is /robot_description).
x-state-publisher: &state_publisher
  <<: *node
  depends_on: [plant]
  environment:
    <<: *environment
    QUARTERCAR_URDF_PARAMS: /tmp/robot_description.yaml

services:
  road:
    <<: *node
    command: ["ros2", "run", "road_profile", "road_node", "--ros-args", "-p", "use_sim_time:=true", "-p", "profile:=step"]
  controller:
    <<: *node
    command: ["ros2", "run", "quartercar_controller", "controller_node", "--ros-args", "-p", "use_sim_time:=true",
              "-p", "controller:=pid"]
  recorder:
    <<: *node
    command: ["ros2", "run", "quartercar_recording", "recorder_node", "--ros-args", "-p", "use_sim_time:=true",
              "-p", "output:=/runs/compose.mcap"]
    volumes: ["../runs:/runs"]
  plant:
    <<: *node
    depends_on: [road, controller, recorder]
    # Starts once its /plant/joint_states readers are matched: the controller, the recorder, robot_state_publisher.
    command: ["ros2", "run", "quartercar_plant", "plant_node", "--ros-args", "-p", "duration:=10.0",
              "-p", "min_state_subscribers:=3"]
  robot_state_publisher:
    <<: *state_publisher
    command: ["ros2", "run", "robot_state_publisher", "robot_state_publisher", "--ros-args",
              "--params-file", "/tmp/robot_description.yaml", "-p", "use_sim_time:=true",
              "-r", "joint_states:=/plant/joint_states",
              "-r", "robot_description:=/robot_state_publisher/robot_description"]
  road_state_publisher:
    <<: *state_publisher
    command: ["ros2", "run", "robot_state_publisher", "robot_state_publisher", "--ros-args",
              "-r", "__node:=road_state_publisher",
              "--params-file", "/tmp/robot_description.yaml", "-p", "use_sim_time:=true",
              "-r", "joint_states:=/plant/road",
              "-r", "robot_description:=/road_state_publisher/robot_description"]
