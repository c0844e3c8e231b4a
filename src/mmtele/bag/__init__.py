"""ROS 2 bags (MCAP) of runs, and offline replay of recordings (needs the ``bag`` extra)."""
