"""Programs that stand in for hardware, outside the library's layers: each runs on its own
(``python -m mmtele.tools.NAME``) and uses the library as a user's program would.

- :mod:`~mmtele.tools.franka_standin`: franky-sim with an object and a pad sensor on ROS 2.
"""
