"""A built-in mechanism with its compiled kernel hidden, so that the generic certification
(:mod:`pkmcheck.validate.generic`) takes it: the tests hold the generic paving to the
closed-form one through it, and ``benchmarks/bench_generic.py`` times it."""

from __future__ import annotations

from pkmcheck.mechanisms import Mechanism


class NoKernel:
    """A mechanism that does not tell the validator its closed forms (``kernel`` is
    ``None``); everything else is the wrapped mechanism's."""

    kernel = None

    def __init__(self, inner: Mechanism) -> None:
        self._inner = inner

    def __getattr__(self, name: str) -> object:
        return getattr(self._inner, name)
