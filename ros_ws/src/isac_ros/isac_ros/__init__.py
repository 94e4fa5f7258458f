"""isac_ros: the ROS 2 glue every isac-uav node uses (rclpy): the slot node base, parameters
declared from their specs, QoS from the topic contract, message conversions, the echo cloud, and
the entry-point body. The core it glues (isac_common and each node package's core modules) imports
no rclpy."""
