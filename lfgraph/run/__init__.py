"""The run layer: a plan executed on dask — each node reused or computed, the schedulers, the
outcomes, then ``results.csv`` and the summary."""
