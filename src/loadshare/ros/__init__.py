"""ROS 1 adapters of loadshare: the controller node, the simulator bridge, launch files, bags.

This package is the only place in loadshare that imports rospy and the ROS message packages
(Debian's ``python3-rospy`` and friends). Importing :mod:`loadshare.ros` itself imports nothing
from ROS; each submodule does what it needs. See ``docs/ros.md``.
"""
