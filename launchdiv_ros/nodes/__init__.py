"""The launchdiv ROS 2 nodes, one a module, each a console script (see docs/interfaces.md).

The computing nodes (panel loads, modal basis, structural response, divergence monitor, 3D view,
flight plan, flight margin) wrap core functions and convert their results to messages
(launchdiv_ros.interfaces.messages); they compute nothing of their own. The recorder writes the
contract's topics to MCAP. The nodes are listed once, in :mod:`.registry`.

No module here imports rclpy at import time of this package: a node module imports it after
:func:`launchdiv_ros.interfaces.rosenv.prepare` (the node classes need rclpy.node.Node).
"""
