"""The vehicle in flight: its trajectory, the atmosphere it flies through, and the flight times
an envelope is evaluated at.

- :mod:`.trajectory`: a flight (time, altitude, Mach, dynamic pressure, propellant fraction) read
  from, and written to, the trajectory CSV (docs/vehicle-config.md, "Trajectory files");
- :mod:`.atmosphere`: the speed of sound of the 1976 standard atmosphere;
- :mod:`.flight_times`: which flight times an envelope solves;
- :mod:`.rocketpy_flight`: the trajectory flown by RocketPy (an optional dependency).

The envelope itself (λ_div along the flight) is :mod:`launchdiv_ros.core.envelope`.
"""
