"""Where the tasks run: dask.distributed, on this machine or on a cluster, or in-process.

:func:`engine` opens one of

* an embedded ``distributed.LocalCluster`` (the default): ``workers`` worker processes
  (default: one per core this process may use), one thread each, each under a nanny
  that restarts it if it dies;
* a client of an existing cluster, ``scheduler="tcp://host:8786"`` (started with
  ``dask scheduler`` and ``dask worker``, or dask-jobqueue); its workers need
  formation-control installed;
* ``workers=0``: no dask at all, the tasks run one after the other in this process
  (the reference the engine's overhead is measured against, and for debugging).

:meth:`Engine.run` submits every task at once and yields ``(item, result, error)`` as
tasks finish.  A task whose worker dies is rerun elsewhere by the scheduler (up to
dask's ``distributed.scheduler.allowed-failures`` times; after that it comes back as an
error and the sweep goes on without it).  With ``log_dir`` each worker writes its log
(and the formation_control messages, e.g. one line per task) to
``log_dir/worker-<name>-<pid>.log``, and a LocalCluster's scheduler and nannies to
``log_dir/scheduler.log``.
"""

from __future__ import annotations

import contextlib
import logging
import os
import warnings
from collections.abc import Callable, Generator, Iterator, Sequence
from pathlib import Path
from typing import Any, TypeVar

__all__ = ["Engine", "default_workers", "engine"]

T = TypeVar("T")


LOCAL_WORKER_CONFIG: dict[str, Any] = {
    "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
    "distributed.worker.profile.enabled": False,
}
"""Dask settings of the embedded LocalCluster's workers.

* Dask's nannies start every worker with ``MALLOC_TRIM_THRESHOLD_=65536``, which makes
  glibc hand freed memory back to the system at once (and fixes its mmap threshold);
  the compiled step allocates and frees small arrays every tick, and under that setting
  the same trials ran 15-22 % slower in a worker than in one process (1,000 entity
  trials, the two runs side by side on 2 cores).  Unset, the same pairs differed by -4
  to +5 %.
* The worker's statistical profiler samples the task thread's stack every 10 ms and
  takes the GIL from it each time; off, the same pairs differed by +1 %.  The
  dashboard's Profile page stays empty for the embedded cluster (a cluster of one's
  own, ``--scheduler``, keeps dask's settings)."""


def default_workers() -> int:
    """One worker per core this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


class Engine:
    """An open engine (see the module docstring); ``dashboard`` is the Dask dashboard's
    address (None in-process or without one), ``workers`` the worker count at start."""

    def __init__(self, client: Any = None, dashboard: str | None = None, workers: int = 0):
        self.client = client
        self.dashboard = dashboard
        self.workers = workers

    @property
    def in_process(self) -> bool:
        return self.client is None

    def run(
        self, fn: Callable[[T], Any], items: Sequence[T], name: str = "task"
    ) -> Iterator[tuple[T, Any, BaseException | None]]:
        """``(item, fn(item), None)`` or ``(item, None, exception)`` as tasks finish."""
        if self.client is None:
            yield from _sequential(fn, items)
            return
        yield from _distributed(self.client, fn, items, name)


def _sequential(
    fn: Callable[[T], Any], items: Sequence[T]
) -> Generator[tuple[T, Any, BaseException | None], None, None]:
    for item in items:
        try:
            result = fn(item)
        except Exception as exc:  # a broken task must not lose the others
            yield item, None, exc
        else:
            yield item, result, None


def _distributed(
    client: Any, fn: Callable[[T], Any], items: Sequence[T], name: str
) -> Generator[tuple[T, Any, BaseException | None], None, None]:
    from dask.base import tokenize
    from distributed import as_completed

    if not items:
        return
    token = tokenize(os.getpid(), id(items), len(items))[:10]
    futures = [
        client.submit(fn, item, key=f"{name}-{k}-{token}", pure=False)
        for k, item in enumerate(items)
    ]
    which = {f.key: item for f, item in zip(futures, items, strict=True)}
    try:
        for fut in as_completed(futures):
            item = which[fut.key]
            try:
                result = fut.result()
            except Exception as exc:  # the task failed, or its workers kept dying
                yield item, None, exc
            else:
                yield item, result, None
            fut.release()
    finally:
        client.cancel([f for f in futures if not f.done()], force=True)


def _port_free(address: str) -> bool:
    """Whether the TCP port of ``[host]:port`` can be bound on the host (all interfaces
    when empty) now. Asked before the cluster starts, because dask's own fallback from a
    busy dashboard port leaves an unclosed socket behind."""
    import socket

    host, _, port = address.rpartition(":")
    if not port.isdigit() or int(port) == 0:
        return True
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        try:
            sock.bind((host, int(port)))
        except OSError:
            return False
    return True


@contextlib.contextmanager
def engine(
    scheduler: str | None = None,
    workers: int | None = None,
    log_dir: Path | None = None,
    dashboard_address: str | None = ":8787",
) -> Iterator[Engine]:
    """Open an engine (see the module docstring); closed (and a LocalCluster shut down)
    on exit.  ``dashboard_address`` None: no dashboard.  ValueError (one line) when the
    scheduler cannot be reached."""
    if scheduler is None and workers == 0:
        yield Engine()
        return
    import dask
    from distributed import Client, LocalCluster

    from formation_control.sweep.worker_logs import LogToFiles, file_handler

    handler: logging.Handler | None = None
    if log_dir is not None:
        log_dir.mkdir(parents=True, exist_ok=True)
        if scheduler is None:  # scheduler and nannies live in this process
            handler = file_handler(log_dir / "scheduler.log")
            logging.getLogger("distributed").addHandler(handler)
    with contextlib.ExitStack() as stack:
        if handler is not None:
            stack.callback(_drop_handler, handler)
        if scheduler is None:
            n = workers or default_workers()
            with warnings.catch_warnings():
                # a dashboard port in use (another cluster) is not an error: the
                # dashboard is served on a free port, and its link is printed
                warnings.filterwarnings("ignore", message="Port .* is already in use")
                if dashboard_address is not None and not _port_free(dashboard_address):
                    dashboard_address = ":0"
                stack.enter_context(dask.config.set(LOCAL_WORKER_CONFIG))
                cluster = stack.enter_context(
                    LocalCluster(
                        n_workers=n,
                        threads_per_worker=1,
                        processes=True,
                        dashboard_address=dashboard_address,
                        silence_logs=logging.WARNING,
                    )
                )
            client = stack.enter_context(Client(cluster))
        else:
            try:
                client = stack.enter_context(Client(scheduler, timeout="20s"))
            except (OSError, TimeoutError) as exc:
                raise ValueError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
            n = len(client.scheduler_info().get("workers", {}))
        if log_dir is not None:
            client.register_plugin(LogToFiles(str(log_dir)), name=LogToFiles.name)
        link = client.dashboard_link if dashboard_address is not None or scheduler else None
        yield Engine(client, link, n)


def _drop_handler(handler: logging.Handler) -> None:
    logging.getLogger("distributed").removeHandler(handler)
    handler.close()
