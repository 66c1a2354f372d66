"""The Dask worker plugin of the batch engine, apart so that only a Dask run imports distributed."""

from __future__ import annotations

from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin

from .batch import warm_kernel


class KernelWarmup(WorkerPlugin):
    """Each worker compiles the kernel once, when it joins (numba's on-disk cache)."""

    name = "ftsmc-kernel-warmup"

    def setup(self, worker: Any) -> None:
        warm_kernel()
