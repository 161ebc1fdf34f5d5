"""Design at scale: sweeps over a design space and constrained optimisation, on Dask."""
