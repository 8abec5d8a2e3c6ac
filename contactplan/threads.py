"""The process's thread limits: BLAS, OpenMP and torch pools, from the run config's ``threads``."""

from __future__ import annotations

import logging
import os
import sys

log = logging.getLogger(__name__)

_limiter = None


def limit_threads(n: int) -> None:
    """Cap every native thread pool of this process at ``n`` threads (``threads:`` in the run config).

    On a small machine the default pools (one thread per core in OpenBLAS, OpenMP and torch) oversubscribe
    the cores as soon as a second process runs, and small solves slow down 10-50x; one thread per run is
    the default, and parallel runs come from Hydra's launchers. Pools loaded later (torch, a solver's
    OpenMP) inherit the cap through the environment variables set here.
    """
    global _limiter
    if n < 1:
        raise ValueError(f"threads must be >= 1, got {n}")
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = str(n)
    from threadpoolctl import threadpool_info, threadpool_limits

    _limiter = threadpool_limits(limits=n)  # kept: the limits hold for the life of the process
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(n)
    pools = ", ".join(f"{p['internal_api']} {p['num_threads']}" for p in threadpool_info())
    log.info("threads: %d per pool (%s)", n, pools or "no native pool loaded yet")
