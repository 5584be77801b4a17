"""Plots of launchdiv_ros results (matplotlib, Agg backend, PNG, axes labelled with units).

Plotting never lives in ``launchdiv_ros.core``; each topic has its own module here.
"""
