"""Studies at scale: the TOML study specification and the sweep that runs it, locally or on Dask."""
