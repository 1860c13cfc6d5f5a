# One service per node, in lockstep on one ROS domain; host networking so that
# Fast DDS discovery works as on one machine. Build: docker compose -f docker/compose.yaml build
x-node: &node
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: quartercar:jazzy
  network_mode: host
  ipc: host
  environment:
    ROS_DOMAIN_ID: "42"
    ROS_AUTOMATIC_DISCOVERY_RANGE: LOCALHOST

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
    command: ["ros2", "run", "quartercar_plant", "plant_node", "--ros-args", "-p", "duration:=10.0",
              "-p", "min_state_subscribers:=2"]
