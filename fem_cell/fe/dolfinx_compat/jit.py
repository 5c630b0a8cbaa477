"""The JIT: the project's cache folder, and the C compiler's build log kept out of the console."""

from __future__ import annotations

import contextlib
import logging
from typing import Any

from ... import _runtime

__all__ = ["jit_options", "quiet_build"]

log = logging.getLogger(__name__)


class _BuildLogFilter(logging.Filter):
    """Turns the C compiler's log lines (distutils, on the root logger) into DEBUG records of ``log``."""

    def __init__(self, show: bool):
        super().__init__()
        self.show = show

    def filter(self, record: logging.LogRecord) -> bool:
        if record.levelno >= logging.WARNING:
            return True
        if self.show:
            log.debug("build: %s", record.getMessage())
        return False


@contextlib.contextmanager
def quiet_build():
    """Keep the form compiler's build log (INFO lines of cffi/distutils on the root logger) at DEBUG.

    cffi sets the root logger's threshold to 0 while it compiles, so every
    ``x86_64-linux-gnu-gcc ...`` line would reach the user's console; the
    filter drops them unless DEBUG was enabled before the build started.
    """
    flt = _BuildLogFilter(log.isEnabledFor(logging.DEBUG))
    root = logging.getLogger()
    root.addFilter(flt)
    try:
        yield
    finally:
        root.removeFilter(flt)


def jit_options() -> dict[str, Any]:
    """JIT options: the project's cache folder, and how long a process waits for another one (e.g. a second
    pytest-xdist worker) that is compiling the same form (FFCx's default, 10 s, is short on a loaded machine)."""
    return {"cache_dir": str(_runtime.cache_dir()), "timeout": 600}
