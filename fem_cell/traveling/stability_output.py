"""Outputs of a stability computation: stability.csv, stability.json and spectrum.png."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ..io import write_summary
from .modes import Spectrum

__all__ = ["write_spectrum"]


def write_spectrum(out_dir: str | Path, sp: Spectrum, extra: dict | None = None) -> dict[str, str]:
    """``stability.csv`` (every eigenvalue with its label), ``stability.json`` (the leading table, the
    translations, settings) and ``spectrum.png``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with (out / "stability.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["re", "im", "mode", "n", "parity", "purity", "shape_weight", "pairing"])
        for m in sp.modes:
            w.writerow([repr(float(m.eigenvalue.real)), repr(float(m.eigenvalue.imag)), m.label, "" if m.n is None else m.n,
                        m.parity or "", f"{m.purity:.4f}", f"{m.shape_weight:.4g}", m.pairing])
    summary = {
        "stable": sp.stable,
        "translations": [{"mode": m.label, "re": m.eigenvalue.real, "im": m.eigenvalue.imag} for m in sp.translations],
        "leading": {f"{n}{par[0]}": {"re": m.eigenvalue.real, "im": m.eigenvalue.imag, "purity": m.purity}
                    for (n, par), m in sorted(sp.leading.items())},
        "size": sp.size, "boundary_vertices": sp.M, "cells": sp.cells,
        "equilibrium_residual": {"boundary_law": sp.equilibrium_residual[0], "b_rows": sp.equilibrium_residual[1]},
        **(extra or {}),
    }
    files = {"csv": str(out / "stability.csv"), "summary": str(write_summary(out / "stability.json", summary))}
    import matplotlib  # only for the figure: a heavy import that the numerics never need

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    ev = np.array([m.eigenvalue for m in sp.modes])
    shape_modes = np.array([m.n is not None for m in sp.modes])
    ax.plot(ev.real[~shape_modes], ev.imag[~shape_modes], ".", color="0.6", ms=3, label="b modes")
    ax.plot(ev.real[shape_modes], ev.imag[shape_modes], "o", ms=3, color="C0", label="shape modes")
    for (n, par), m in sp.leading.items():
        ax.annotate(f"{n}{par[0]}", (m.eigenvalue.real, m.eigenvalue.imag), fontsize=6, xytext=(2, 4 if par ==
                    "even" else -8), textcoords="offset points")
    lo = min(m.eigenvalue.real for m in sp.leading.values()) if sp.leading else -10.0
    ax.set_xlim(1.2 * lo, max(5.0, 0.05 * abs(lo)))
    ax.axvline(0.0, color="k", lw=0.5)
    ax.set_xlabel("Re lambda")
    ax.set_ylabel("Im lambda")
    ax.legend(fontsize=7)
    ax.set_title(f"spectrum in the moving frame ({'stable' if sp.stable else 'unstable'}; translations "
                 f"{', '.join(f'{m.eigenvalue.real:.2g}' for m in sp.translations)})", fontsize=8)
    fig.savefig(out / "spectrum.png", dpi=130, bbox_inches="tight")
    plt.close(fig)
    files["png"] = str(out / "spectrum.png")
    return files
