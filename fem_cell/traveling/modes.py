r"""The eigenvalues of the linearised moving-frame problem, labelled: :class:`Mode` and :class:`Spectrum`.

A mode is labelled by the dominant Fourier mode ``n`` of its boundary displacement and its parity (``even``:
``cos(n theta)``, symmetric about the x-axis; ``odd``: ``sin``); :mod:`.classify` gives the labels,
:mod:`.stability` the eigenvalues.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

__all__ = ["MODES_N", "Mode", "Spectrum"]

#: Fourier modes of the normal displacement that are reported (even and odd).
MODES_N = tuple(range(9))


@dataclass
class Mode:
    """One eigenvalue with the Fourier label of its boundary displacement.

    Attributes
    ----------
    eigenvalue : complex
    n : int or None
        Dominant Fourier mode of the normal displacement (``None``: a mode of b alone).
    parity : str or None
        ``"even"`` (cos, symmetric about the x-axis) or ``"odd"`` (sin).
    purity : float
        Share of mode ``n`` in the displacement's power (for ``n != 1`` without the mode-1 part).
    shape_weight : float
        ``|zeta|/R`` against ``|b - b*|/b0``.
    even_fraction : float
        Cos share of mode ``n``.
    pairing : str
        How the mode got its parity (see :func:`classify`): ``""`` by itself; one of a cos/sin pair:
        ``"double"`` (a double eigenvalue, labelled from its eigenspace, ``eigenvalue`` the mean of the two),
        ``"conjugate"`` (a complex-conjugate pair, labelled from its real plane) or ``"split"`` (two real
        eigenvalues, the more even one is even).
    """

    eigenvalue: complex
    n: int | None
    parity: str | None
    purity: float
    shape_weight: float
    even_fraction: float = math.nan
    pairing: str = ""

    @property
    def label(self) -> str:
        return "b" if self.n is None else f"{self.n}{'e' if self.parity == 'even' else 'o'}"


@dataclass
class Spectrum:
    """Eigenvalues of the linearised moving-frame problem, labelled.

    Attributes
    ----------
    modes : list of Mode
        All computed eigenvalues, by decreasing real part.
    leading : dict
        ``{(n, parity): Mode}``: the rightmost eigenvalue whose displacement is mainly mode ``n`` of that
        parity, ``n`` in :data:`MODES_N`.
    translations : list of Mode
        The two neutral modes (mode 1 even: x; mode 1 odd: y).
    stable : bool
        All eigenvalues except the translations have negative real part.
    """

    modes: list[Mode]
    leading: dict[tuple[int, str], Mode]
    translations: list[Mode]
    stable: bool
    size: int
    M: int
    cells: int
    equilibrium_residual: tuple[float, float] = (math.nan, math.nan)
    info: dict[str, Any] = field(default_factory=dict)

    def others(self) -> list[Mode]:
        """The modes except the translations, by decreasing real part."""
        ids = {id(m) for m in self.translations}
        return [m for m in self.modes if id(m) not in ids]

    def table(self) -> str:
        """Markdown table of the leading eigenvalue per mode number and parity."""
        lines = ["| mode n | even (cos) | odd (sin) |", "|---|---|---|"]
        for n in MODES_N:
            cells = []
            for par in ("even", "odd"):
                m = self.leading.get((n, par))
                cells.append("" if m is None else _fmt_ev(m.eigenvalue))
            lines.append(f"| {n} | " + " | ".join(cells) + " |")
        return "\n".join(lines)


def _fmt_ev(z: complex) -> str:
    if abs(z.imag) < 1e-9 * max(1.0, abs(z.real)):
        return f"{z.real:.6g}"
    return f"{z.real:.6g} {'+' if z.imag >= 0 else '-'} {abs(z.imag):.4g}i"
