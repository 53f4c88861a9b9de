"""Sweeps and batches on Dask: the cluster connection they share (:mod:`.cluster`)."""
