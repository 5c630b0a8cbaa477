"""What a process spends compiling: numba kernels and FFCx forms.

::

    with CompileMeter() as meter:
        ...                      # anything that may compile
    meter.numba_s, meter.ffcx_s  # seconds (top-level numba compiles, FFCx builds)
    meter.kernels                # {kernel name: seconds of its own compile, without the kernels it calls}

numba reports each compile through its event API (``numba:compile``), and
only real compiles: a kernel loaded from the on-disk cache is no event.
A kernel compiled while another one compiles (a callee, an inlined helper)
is nested in the caller's event; :attr:`CompileMeter.numba_s` counts the
outermost events only, :attr:`CompileMeter.kernels` each kernel's time less
its callees'. FFCx builds a form's C module only when its disk cache misses;
the meter times that build (``ffcx.codegeneration.jit._compile_objects``).
"""

from __future__ import annotations

import time
from typing import Any, Callable

__all__ = ["CompileMeter", "kernel_name"]


def kernel_name(dispatcher: Any) -> str:
    """``module.function`` of a numba dispatcher, without the ``fem_cell.`` prefix."""
    fn = getattr(dispatcher, "py_func", None)
    if fn is None:
        return repr(dispatcher)
    mod = (fn.__module__ or "numba").removeprefix("fem_cell.")
    return f"{mod}.{fn.__qualname__}"


class CompileMeter:
    """A context manager that records numba and FFCx compile times while it is active (not re-entrant).

    Parameters
    ----------
    clock : callable
        The clock of the times: wall time (default) or ``time.process_time`` (CPU time of this process, which
        other processes on the machine do not inflate).
    """

    def __init__(self, clock: Callable[[], float] = time.perf_counter) -> None:
        self.clock = clock
        self.numba_s = 0.0
        self.ffcx_s = 0.0
        self.ffcx_builds = 0
        self.kernels: dict[str, float] = {}
        self.signatures: dict[str, int] = {}
        self._stack: list[list[Any]] = []
        self._listener = None
        self._ffcx_patch: tuple[Any, Any] | None = None

    # numba --------------------------------------------------------------
    def _on_start(self, event: Any) -> None:
        self._stack.append([event.data["dispatcher"], self.clock(), 0.0])

    def _on_end(self, event: Any) -> None:
        dispatcher, t0, nested = self._stack.pop()
        dt = self.clock() - t0
        name = kernel_name(dispatcher)
        self.kernels[name] = self.kernels.get(name, 0.0) + dt - nested
        self.signatures[name] = self.signatures.get(name, 0) + 1
        if self._stack:
            self._stack[-1][2] += dt
        else:
            self.numba_s += dt

    @property
    def compiled(self) -> int:
        """Signatures compiled (not loaded from the cache): fem_cell's kernels and the numba library functions
        they call (numba compiles those, e.g. ``np.empty``, for each new type too)."""
        return sum(self.signatures.values())

    @property
    def own(self) -> int:
        """Signatures of fem_cell's own kernels compiled."""
        return sum(n for name, n in self.signatures.items() if not name.startswith("numba."))

    def __enter__(self) -> "CompileMeter":
        from numba.core import event

        meter = self

        class _Listener(event.Listener):
            def on_start(self, ev: Any) -> None:
                meter._on_start(ev)

            def on_end(self, ev: Any) -> None:
                meter._on_end(ev)

        self._listener = _Listener()
        event.register("numba:compile", self._listener)
        self._patch_ffcx()
        return self

    def __exit__(self, *exc: object) -> None:
        from numba.core import event

        event.unregister("numba:compile", self._listener)
        if self._ffcx_patch is not None:
            module, original = self._ffcx_patch
            module._compile_objects = original
            self._ffcx_patch = None

    # FFCx ---------------------------------------------------------------
    def _patch_ffcx(self) -> None:
        try:
            from ffcx.codegeneration import jit
        except ImportError:  # no DOLFINx stack: nothing of FFCx to time
            return
        original = jit._compile_objects
        meter = self

        def timed(*args: Any, **kwargs: Any) -> Any:
            t0 = meter.clock()
            try:
                return original(*args, **kwargs)
            finally:
                meter.ffcx_s += meter.clock() - t0
                meter.ffcx_builds += 1

        jit._compile_objects = timed
        self._ffcx_patch = (jit, original)
