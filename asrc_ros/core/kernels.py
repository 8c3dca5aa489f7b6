"""
Compiled kernels from the one source of the equations.

A plant's hot loop is written once, as plain Python on floats (it runs as it is, and tests
read it as the equations). :class:`Kernel` compiles that same function with numba
(``njit``, cached on disk next to the source, so a later process loads it in milliseconds)
the first time it is needed, together with the helpers it calls, which stay plain Python
functions for everyone else. Without numba, or with ``ASRC_JIT=0`` in the environment, the
Python function runs: slower, the same numbers (the tests compare both).

Usage::

    def _friction(w, ...): ...              # plain Python, called by methods and tests
    def _integrate(...): ... _friction(...) # the hot loop, plain Python
    INTEGRATE = Kernel(_integrate, helpers=(_friction,))
    INTEGRATE(...)                          # compiled when numba is there
"""

from __future__ import annotations

import os
import types
from typing import Callable, Sequence

__all__ = ['Kernel', 'jit_enabled']


def jit_enabled() -> bool:
    """Whether kernels compile: numba importable and ``ASRC_JIT`` not ``0``."""
    if os.environ.get('ASRC_JIT', '1') == '0':
        return False
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


class Kernel:
    """A plain Python function, and its compiled twin once :meth:`ready` is called."""

    def __init__(self, fn: Callable, helpers: Sequence[Callable] = (),
                 warm: tuple | None = None) -> None:
        self.py = fn
        self.helpers = tuple(helpers)
        self.warm = warm            #: arguments of a call that compiles it (types as in use)
        self._fn: Callable | None = None

    def ready(self) -> Callable:
        """Return the function to call: compiled (loaded from the cache) when possible."""
        if self._fn is None:
            fn = self._compile() if jit_enabled() else self.py
            if self.warm is not None and fn is not self.py:
                fn(*self.warm)          # compile (or load from the cache) now, not mid-run
            self._fn = fn
        return self._fn

    @property
    def compiled(self) -> bool:
        """Whether the compiled twin runs."""
        return self.ready() is not self.py

    def _compile(self) -> Callable:
        import numba
        glob = dict(self.py.__globals__)
        for helper in self.helpers:
            glob[helper.__name__] = numba.njit(cache=True, nogil=True)(_rebind(helper, glob))
        return numba.njit(cache=True, nogil=True)(_rebind(self.py, glob))

    def __call__(self, *args):
        """Call the kernel."""
        return (self._fn or self.ready())(*args)


def _rebind(fn: Callable, glob: dict) -> Callable:
    """``fn`` seeing ``glob`` as its globals (the helpers compiled), same code and name."""
    out = types.FunctionType(fn.__code__, glob, fn.__name__, fn.__defaults__, fn.__closure__)
    out.__qualname__ = fn.__qualname__
    out.__module__ = fn.__module__
    return out
