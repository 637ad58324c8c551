# Each node of the landing graph as its own service, started with `ros2 run` and its shipped params file
# (this package's config/) on the image of docker/Dockerfile. Not buildable on our CI machines (no Docker
# engine); elsewhere, from the repo root:
#   docker compose -f src/acls_bringup/compose.yaml up --abort-on-container-exit
# The services share the host network (DDS discovery), one ROS_DOMAIN_ID, and ./runs for the recording.
x-node: &node
  image: acls
  build: {context: ../.., dockerfile: docker/Dockerfile}
  network_mode: host
  ipc: host                       # Fast DDS shared-memory transport between the containers
  environment:
    ROS_DOMAIN_ID: "42"
    OPENBLAS_NUM_THREADS: "1"

services:
  recorder:
    <<: *node
    command: ros2 run acls_graph recorder --ros-args --params-file /ws/install/acls_bringup/share/acls_bringup/config/recorder.yaml -p use_sim_time:=true -p output:=/runs/run.mcap
               -p exit_when_complete:=true
    volumes: ["../../runs:/runs"]
  guidance:
    <<: *node
    command: ros2 run acls_control guidance_node --ros-args --params-file /ws/install/acls_bringup/share/acls_bringup/config/guidance.yaml -p use_sim_time:=true
  lqti:
    <<: *node
    command: ros2 run acls_control lqti_node --ros-args --params-file /ws/install/acls_bringup/share/acls_bringup/config/lqti.yaml -p use_sim_time:=true
  mpc:
    <<: *node
    command: ros2 run acls_control mpc_node --ros-args --params-file /ws/install/acls_bringup/share/acls_bringup/config/mpc.yaml -p use_sim_time:=true
  supervisor:
    <<: *node
    command: ros2 run acls_control supervisor_node --ros-args --params-file /ws/install/acls_bringup/share/acls_bringup/config/supervisor.yaml -p use_sim_time:=true
  sim:
    <<: *node
    # starts stepping once the five other nodes subscribe to the UAV state
    command: ros2 run acls_sim sim_node --ros-args --params-file /ws/install/acls_bringup/share/acls_bringup/config/sim.yaml -p use_sim_time:=true -p scenario:=paper -p min_subscribers:=5
  live_view:
    <<: *node
    # the run on Foxglove's WebSocket protocol: Foxglove -> Open connection -> ws://localhost:8765
    profiles: ["live"]            # docker compose --profile live ... up
    command: ros2 run acls_graph live_view --ros-args --params-file /ws/install/acls_bringup/share/acls_bringup/config/live_view.yaml -p use_sim_time:=true -p port:=8765
