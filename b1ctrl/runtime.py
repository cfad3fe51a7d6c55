"""Process-wide runtime settings of the command line and the main job's worker processes.

BLAS threads. numpy and scipy wheels each ship OpenBLAS with one thread per core. Every matrix
b1ctrl factorises is small (12 x 12 Jacobians, 100-200 square Floquet problems, sparse LU) and
the main job already uses the second core for a worker process; with a second BLAS thread
contending for a busy core, OpenBLAS's spin-waits made a 132 x 132 ``eigvals`` take 1.2 s instead
of 0.01 s (measured on this 2-core machine under load). The command line therefore runs with one
BLAS thread per process unless ``B1CTRL_BLAS_THREADS`` says otherwise; library users keep their
own setting (nothing here runs on import).
"""
from __future__ import annotations

import os

__all__ = ["blas_threads", "limit_blas_threads"]


def blas_threads() -> int:
    """BLAS threads per process for the command line: ``$B1CTRL_BLAS_THREADS`` or 1.

    Returns
    -------
    int
        At least 1; a value that is not a positive integer counts as 1.
    """
    try:
        return max(1, int(os.environ.get("B1CTRL_BLAS_THREADS", "1")))
    except ValueError:
        return 1


def limit_blas_threads(n=None):
    """Limit the BLAS/OpenMP thread pools of this process (threadpoolctl) to ``n`` threads.

    Parameters
    ----------
    n : int, optional
        Threads (default :func:`blas_threads`).

    Returns
    -------
    threadpoolctl.threadpool_limits
        Usable as a context manager (restores the pools on exit); called as a plain function the
        limit holds until the process ends (worker-process initialisers).
    """
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=blas_threads() if n is None else int(n))
