"""Batch validation: a library of programs × machines (× work offsets), one Dask task a
pair, on worker processes of this host or on a cluster started by hand.

- :mod:`~pkmcheck.batch.cluster`: the Dask client (:func:`~pkmcheck.batch.cluster.open_client`);
- :mod:`~pkmcheck.batch.task`: what one task runs on a worker (``pkmcheck validate``'s
  check of one program on one machine);
- :mod:`~pkmcheck.batch.run`: the pairs, their content keys, the results table and the
  reports, resuming a batch that was stopped.

Importing this package loads nothing: Dask is imported by the functions that use it.
"""
