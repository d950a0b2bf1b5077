"""The ROS 2 layer every hsehv node shares (rclpy only; no hsehv library imports).

- :mod:`hsehv_ros.entry`: ``run()``, the ros2/examples entry and shutdown idiom with one-line start-up errors.
- :mod:`hsehv_ros.parameters`: parameter specs, defaults from the package's ``config/*.yaml``, validation.
- :mod:`hsehv_ros.qos`: the QoS of the hsehv data streams.
- :mod:`hsehv_ros.stamps`: ``builtin_interfaces/Time`` from and to seconds and integer nanoseconds.
- :mod:`hsehv_ros.paths`: installed share files and checks on paths named in requests.
- :mod:`hsehv_ros.graph`: a second publisher on a topic, said once it outlives a dead one's DDS lease.
"""
