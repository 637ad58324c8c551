# ACLS on a full ROS 2 Kilted install (ros2cli, launch, rosbag2 available).
# Build from the repo root:  docker build -f docker/Dockerfile -t acls .
FROM ros:kilted-ros-base

SHELL ["/bin/bash", "-o", "pipefail", "-c"]

RUN apt-get update \
 && apt-get install -y --no-install-recommends python3-pip python3-numpy python3-scipy python3-yaml python3-matplotlib \
 && rm -rf /var/lib/apt/lists/*
# pins as in requirements-core.txt (numpy/scipy/yaml come from the distribution)
RUN pip install --no-cache-dir --break-system-packages \
      osqp==1.1.3 mcap==1.6.0 mcap-ros2-support==0.6.0 rosbags==0.11.9

WORKDIR /ws
COPY src /ws/src
RUN source /opt/ros/kilted/setup.bash \
 && colcon build --event-handlers console_direct- console_cohesion+ \
      --cmake-args -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=OFF \
 && rm -rf build log

RUN printf '%s\n' '#!/bin/bash' 'set -e' \
      'source /opt/ros/kilted/setup.bash' 'source /ws/install/setup.bash' 'exec "$@"' \
      > /acls_entrypoint.sh \
 && chmod +x /acls_entrypoint.sh
ENV PYTHONUNBUFFERED=1
ENTRYPOINT ["/acls_entrypoint.sh"]
CMD ["ros2", "run", "acls_bringup", "launch_landing"]
