"""A dask worker plugin writing each worker's log to a file of the sweep's logs folder."""

from __future__ import annotations

import logging
import os
from pathlib import Path
from typing import Any

from distributed import WorkerPlugin

__all__ = ["LogToFiles", "file_handler"]

_FORMAT = "%(asctime)s %(name)s %(levelname)s %(message)s"
_LOGGERS = ("distributed", "formation_control")


def file_handler(path: Path) -> logging.Handler:
    handler = logging.FileHandler(path)
    handler.setFormatter(logging.Formatter(_FORMAT))
    handler.setLevel(logging.INFO)
    return handler


class LogToFiles(WorkerPlugin):
    """A dask worker plugin: the worker's log to ``folder/worker-<name>-<pid>.log``
    (on the worker's machine; a folder it cannot create is skipped)."""

    name = "formation-control-logs"

    def __init__(self, folder: str) -> None:
        self.folder = folder
        self._handler: logging.Handler | None = None

    def setup(self, worker: Any) -> None:
        try:
            Path(self.folder).mkdir(parents=True, exist_ok=True)
            safe = str(worker.name).replace("/", "_").replace(":", "_")
            handler = file_handler(Path(self.folder) / f"worker-{safe}-{os.getpid()}.log")
        except OSError:
            return
        self._handler = handler
        for name in _LOGGERS:
            logger = logging.getLogger(name)
            for h in logger.handlers:  # keep the terminal as quiet as it was
                if isinstance(h, logging.StreamHandler) and not isinstance(h, logging.FileHandler):
                    h.setLevel(max(h.level, logging.WARNING))
            logger.addHandler(handler)
            logger.setLevel(logging.INFO)

    def teardown(self, worker: Any) -> None:
        if self._handler is not None:
            for name in _LOGGERS:
                logging.getLogger(name).removeHandler(self._handler)
            self._handler.close()
