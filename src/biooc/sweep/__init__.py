"""Sweeps and multi-start: a grid of solves (scenarios x criteria x N x scenario fields x
seeds) run on a local process pool or a Dask cluster; see :mod:`biooc.sweep.runner`."""
