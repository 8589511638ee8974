"""Parameter sweeps on Dask: the sweep file, the runners, the result table and plots."""
