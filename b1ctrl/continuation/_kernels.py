"""Compiled per-interval kernels of the collocation engine (numba), with a pure-numpy fallback.

The periodic-orbit Newton step spends most of its time in small per-interval work: the
collocation blocks of every mesh interval, their elimination (condensation of parameters,
:mod:`.condensation`) and the back-substitution. In numpy that work is a few dozen array
calls of 2-20 us each per Newton iteration, whatever the problem size; compiled, it is a few
loops over a few thousand numbers. The loops are in :mod:`._kernels_nb`.

numba is optional. Without it (not installed, or ``B1CTRL_NUMBA=0`` in the environment) or
with :data:`ENABLED` set to False at run time, every caller takes its numpy path, which
computes the same quantities (the tests compare both to ~1e-12). numba is imported on the
first use of a kernel, not with the package; the kernels are compiled then and cached on disk
(``cache=True``), so a fresh install pays the compilation once (:func:`warm_up` measures it).

Nothing here knows about the user's ``f``: it stays Python, called on all collocation points
at once between two kernels.
"""
from __future__ import annotations

import importlib.util
import os

__all__ = ["AVAILABLE", "ENABLED", "get", "warm_up"]

#: numba is installed and not switched off by ``B1CTRL_NUMBA=0``.
AVAILABLE = (os.environ.get("B1CTRL_NUMBA", "1").strip().lower() not in ("0", "false", "no", "off")
             and importlib.util.find_spec("numba") is not None)

#: Use the compiled kernels (when :data:`AVAILABLE`). Tests switch it off to run the numpy path.
ENABLED = True

_mod = None


def get():
    """The kernel module (:mod:`._kernels_nb`), or None when the numpy path is to be taken."""
    global _mod, AVAILABLE
    if not (ENABLED and AVAILABLE):
        return None
    if _mod is None:
        try:
            from . import _kernels_nb
        except ImportError:  # pragma: no cover - a broken numba installation
            AVAILABLE = False
            return None
        _mod = _kernels_nb
    return _mod


def warm_up():
    """Compile (or load from the on-disk cache) every kernel on a tiny problem; returns the CPU
    seconds it took, numba's import included (0 without numba). The first call after an install
    measures the JIT cost."""
    import time

    import numpy as np

    t0 = time.process_time()
    k = get()
    if k is None:
        return 0.0
    N, m, n = 2, 2, 2
    Xn = np.ones((N * m + 1, n))
    Lz = np.ones((m, m + 1))
    Xc = k.colloc_points(Xn, Lz, m)
    A = np.zeros((N * m, n, n))
    r, blocks, dT, dp = k.colloc_blocks(Xn, Xc, A, Xc, np.full(N, 0.5), 1.0, Lz, Lz, m, True)
    k.colloc_blocks(Xn, Xc, np.empty((0, n, n)), Xc, np.full(N, 0.5), 1.0, Lz, Lz, m, False)
    rng = np.random.default_rng(0)
    Ab = rng.standard_normal((N, m * n, (m + 1) * n)) + 4.0 * np.eye(m * n, (m + 1) * n, n)
    nx = (N * m + 1) * n
    z = np.zeros(nx + 2)
    for use_rc in (True, False):
        out = k.condense_struct(Ab, dT, dp, r, use_rc, rng.standard_normal(nx),
                                rng.standard_normal(nx + 2), N, m, n, 1e8)
        for rk in (r, np.empty(0)):
            k.struct_solve(*out[1:7], rk, z, *out[7:12], N, m, n)
    st, LU, piv, WA, cI, rI, Bx, Bg, s = k._eliminate(Ab, dT, dp, r, True, np.ones(nx),
                                                      np.ones(nx + 2), N, m, n, 1e8)
    k.reduced_dense(WA, Bx, Bg, N, m, n)
    P = np.ascontiguousarray(rng.standard_normal((3, n, n)))
    k.floquet_groups(P, 1e6)
    k.floquet_groups(P, 1.0)
    k.cluster_roots(np.ones(2 * n, complex), 2, n)
    k.floquet_pencil(P)
    k.orbit_extrema(np.linspace(0.0, 1.0, N + 1), Xn, Lz, m, 8 * N)
    Xpm, h = k.fd_points(Xc, 6e-6)
    k.fd_jacobian(Xpm, h)
    return time.process_time() - t0
