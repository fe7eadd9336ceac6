"""Where a campaign's cells run: local processes, a Dask ``LocalCluster``, or a running Dask cluster.

A campaign (``irf-gait envelope``, ``irf-gait push``) is a list of independent, seeded closed-loop
walks: one function applied to each task. :class:`CellRunner` runs that same function wherever it
is told, and hands back each result as it completes (for the console's progress) and all of them
in the tasks' order (for the output files), so nothing downstream knows where a cell ran.

- neither ``scheduler`` nor ``cluster``: a ``ProcessPoolExecutor`` of ``jobs`` processes (default:
  the cores), as before;
- ``cluster="local"``: a Dask ``LocalCluster`` of ``jobs`` worker processes, one thread each (a
  simulator per process, as the local pool has);
- ``scheduler="tcp://host:8786"``: a running ``distributed`` scheduler and its workers on any
  hosts, each with this package installed (``dask worker ADDRESS --nthreads 1 --nworkers N``).

On Dask, a cell whose worker dies (killed, out of memory, its host gone) is run again on another
worker by the scheduler (``distributed.scheduler.allowed-failures``, 3 by default): the campaign
finishes with every cell. The dashboard (``Client.dashboard_link``) is printed when ``bokeh`` is
installed; without it the campaign runs the same.
"""

from __future__ import annotations

import importlib.util
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from irf_gait_ros.errors import ConfigError, IrfGaitError

CLUSTERS = ("local",)
CONNECT_TIMEOUT_S = 10.0


@dataclass(frozen=True)
class CellRunner:
    """Where the cells run (see the module docstring); ``jobs``: local processes or local workers."""

    jobs: int | None = None
    scheduler: str | None = None
    cluster: str | None = None

    def __post_init__(self) -> None:
        if self.scheduler is not None and self.cluster is not None:
            raise ConfigError("give --scheduler or --cluster, not both")
        if self.cluster is not None and self.cluster not in CLUSTERS:
            raise ConfigError(f"--cluster takes {', '.join(CLUSTERS)}; got {self.cluster!r}")
        if self.scheduler is not None and not self.scheduler.strip():
            raise ConfigError("--scheduler needs an address, e.g. tcp://host:8786")
        if self.jobs is not None and self.jobs < 1:
            raise ConfigError(f"--jobs must be >= 1; got {self.jobs}")

    @property
    def on_dask(self) -> bool:
        return self.scheduler is not None or self.cluster is not None

    def workers_for(self, tasks: int) -> int:
        return max(1, min(tasks, self.jobs or os.cpu_count() or 1))

    def run(
        self,
        function: Callable[[Any], Any],
        tasks: Sequence[Any],
        on_result: Callable[[int, int, Any], None] | None = None,
    ) -> list[Any]:
        """``function(task)`` for every task; ``on_result(done, total, result)`` as each completes;
        the results in the tasks' order. ``function`` must be importable by name (a module-level
        function: Dask workers on other hosts import it from this package)."""
        results: list[Any] = [None] * len(tasks)
        if not tasks:
            return results
        completed = self._dask(function, tasks) if self.on_dask else self._local(function, tasks)
        for done, (index, result) in enumerate(completed, 1):
            results[index] = result
            if on_result is not None:
                on_result(done, len(tasks), result)
        return results

    def _local(self, function: Callable[[Any], Any], tasks: Sequence[Any]) -> Iterator[tuple[int, Any]]:
        with ProcessPoolExecutor(max_workers=self.workers_for(len(tasks))) as pool:
            futures = {pool.submit(function, task): i for i, task in enumerate(tasks)}
            for future in as_completed(futures):
                yield futures[future], future.result()

    def _dask(self, function: Callable[[Any], Any], tasks: Sequence[Any]) -> Iterator[tuple[int, Any]]:
        from distributed import as_completed as dask_completed

        with self._client(len(tasks)) as client:
            if importlib.util.find_spec("bokeh") is not None:
                print(f"Dask dashboard: {client.dashboard_link}", flush=True)
            # pure=False: each cell is run, never taken from a cache of an earlier, equal task.
            futures = client.map(function, list(tasks), pure=False)
            index = {future.key: i for i, future in enumerate(futures)}
            for future in dask_completed(futures):
                yield index[future.key], future.result()

    @contextmanager
    def _client(self, tasks: int) -> Iterator[Any]:
        from distributed import Client, LocalCluster

        if self.cluster == "local":
            # One thread per worker: each worker process holds one simulator at a time, as a
            # process of the local pool does. No dashboard port unless bokeh can serve it.
            dashboard = ":0" if importlib.util.find_spec("bokeh") is not None else None
            with (
                LocalCluster(
                    n_workers=self.workers_for(tasks),
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=dashboard,
                ) as cluster,
                Client(cluster) as client,
            ):
                yield client
            return
        try:
            client = Client(self.scheduler, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError, ValueError) as exc:
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise IrfGaitError(f"--scheduler {self.scheduler}: cannot connect ({reason})") from None
        try:
            yield client
        finally:
            client.close()
