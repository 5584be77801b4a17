"""Numerics of launchdiv_ros: vehicle model, panel method, TMM, response, divergence.

Nothing in this package imports rclpy (a test enforces it), so every function here can be
used from a notebook or a script.
"""
