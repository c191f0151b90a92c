"""Keeping BLAS threads under control for the library's small dense work.

The matrices of a wing run are small (tens to a few hundred rows): a threaded BLAS gains
nothing on them and, on a busy machine, its threads oversubscribe the cores (one UAV run
took 49 s instead of 16 s with the default OpenBLAS threads while another process ran).
:func:`blas_threads` limits the BLAS/OpenMP pools for a block with ``threadpoolctl``; the
simulators and the campaign workers run inside it. ``AVC_MJ_BLAS_THREADS`` overrides the
limit (an integer >= 1) for studies that do large dense work.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator

from avc_mj.core.errors import ConfigError

#: Default BLAS threads for the library's own work.
DEFAULT_BLAS_THREADS = 1

ENV_VAR = "AVC_MJ_BLAS_THREADS"


def blas_thread_limit() -> int:
    """The limit in force: ``AVC_MJ_BLAS_THREADS`` if set, else :data:`DEFAULT_BLAS_THREADS`."""
    raw = os.environ.get(ENV_VAR)
    if raw is None or raw == "":
        return DEFAULT_BLAS_THREADS
    try:
        n = int(raw)
    except ValueError:
        n = 0
    if n < 1:
        raise ConfigError("<environment>", ENV_VAR, raw, "an integer >= 1")
    return n


@contextlib.contextmanager
def blas_threads(limit: int | None = None) -> Iterator[None]:
    """Limit BLAS (and OpenMP) thread pools to ``limit`` threads inside the block.

    Nested uses are cheap (threadpoolctl restores the previous limits on exit).
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=limit or blas_thread_limit(), user_api="blas"):
        yield
