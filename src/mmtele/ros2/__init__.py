"""ROS 2 without rclpy: mmtele's topics on ROS 2's DDS, through Cyclone DDS (the ``ros2`` extra).

- :mod:`mmtele.ros2.types`: ROS 2 message types as DDS types, built from rosbags' definitions.
- :mod:`mmtele.ros2.domain`: a participant (loopback unless told otherwise), ROS 2's topic names
  and its default QoS.
- :mod:`mmtele.ros2.source`: a topic as a measurement source (a fingertip sensor's
  ``WrenchStamped`` as the finger force).
- :mod:`mmtele.ros2.publisher`: a live side's record on the bag's topics, for RViz, PlotJuggler
  and Foxglove.
"""
