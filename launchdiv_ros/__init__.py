"""launchdiv_ros: aeroelastic divergence of slender unguided launch vehicles."""

__version__ = "0.1.0"
