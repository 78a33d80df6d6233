"""ROS glue shared by the nodes: message <-> core type conversions and checked parameters.

Only this sub-package (and nodes/) imports rospy or ROS message modules; the rest of
``leela_docking`` stays pure.
"""
