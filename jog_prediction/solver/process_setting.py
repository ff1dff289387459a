"""A process-wide setting held while any solve runs: applied when the first one starts, undone after the last
(solves may nest, a cached start falling back to the full solve, or run in several threads of one node)."""
from __future__ import annotations

import threading
from contextlib import contextmanager
from typing import Callable, Iterator


class ProcessSetting:
    def __init__(self, apply: Callable[[], None], undo: Callable[[], None]) -> None:
        self._apply, self._undo = apply, undo
        self._lock = threading.Lock()
        self._holders = 0

    @contextmanager
    def held(self) -> Iterator[None]:
        with self._lock:
            self._holders += 1
            if self._holders == 1:
                self._apply()
        try:
            yield
        finally:
            with self._lock:
                self._holders -= 1
                if self._holders == 0:
                    self._undo()
