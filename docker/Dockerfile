# isac-uav on the official ROS 2 Jazzy image. Keep in step with the Makefile and requirements.txt:
# the same pinned non-ROS packages, the same colcon build of ros_ws. (No Docker engine runs on the
# project's CI machines, so this file is not built there.)
FROM ros:jazzy-ros-base

SHELL ["/bin/bash", "-c"]
RUN apt-get update \
 && apt-get install -y --no-install-recommends python3-pip python3-colcon-common-extensions \
      ros-jazzy-common-interfaces ros-jazzy-rosbag2-storage-mcap \
 && rm -rf /var/lib/apt/lists/*

# The non-ROS dependencies, at the versions requirements.txt pins (ROS itself comes from apt here).
COPY requirements.txt /tmp/requirements.txt
# --ignore-installed: the image's apt-installed numpy and PyYAML have no pip RECORD to uninstall;
# the pinned versions go to /usr/local and take precedence.
RUN grep -v -e '^ros-jazzy-' -e '^colcon-' -e '^setuptools' /tmp/requirements.txt > /tmp/requirements-nonros.txt \
 && pip3 install --break-system-packages --ignore-installed --no-cache-dir -r /tmp/requirements-nonros.txt

WORKDIR /opt/isac_uav
COPY ros_ws/src ros_ws/src
RUN source /opt/ros/jazzy/setup.bash && cd ros_ws && colcon build

ENV ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
RUN printf 'source /opt/ros/jazzy/setup.bash\nsource /opt/isac_uav/ros_ws/install/setup.bash\nexec "$@"\n' \
      > /entrypoint.sh && chmod +x /entrypoint.sh
ENTRYPOINT ["/bin/bash", "/entrypoint.sh"]
CMD ["ros2", "run", "isac_planner", "planner_node"]
