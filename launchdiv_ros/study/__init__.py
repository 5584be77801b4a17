"""Monte Carlo studies of a vehicle's margin: the Dask engine (``engine``) and the result files
(``records``: the sample table in Parquet, the summary JSON, the replay of one sample).

The numerics of one sample, the sampling and the summary are in launchdiv_ros.core
(``uncertainty``, ``perturbation``, ``montecarlo``, ``statistics``): this package only runs them
and writes what they give.
"""
