"""The circle scene to T = 0.1 on every installed DOLFINx: the same numbers on each?

Legs (each skipped with a note when absent):

* DOLFINx 0.5.2: Debian 12's, through ``.venv`` (``make setup``);
* DOLFINx 0.11: the PyPI wheel, through ``.venv-dolfinx-current`` (``make test-dolfinx-current``);
* DOLFINx 0.9: Debian 13's, in the trixie chroot of ``make test-debian13`` (as root).

Each leg runs ``fem-cell run demos/scenes/circle.toml --set time.T=0.1`` on this tree's code (gmsh is the
same PyPI wheel everywhere, so the meshes are the same) and reports the final area, perimeter and
centroid xc; then their relative differences to the first leg. With ``--stages`` it runs instead
``benchmarks/bench_fe.py``'s per-step stage table on the venv legs, one after the other. Run::

    .venv/bin/python benchmarks/versions.py [--T 0.1] [--legs 0.5.2,0.11,0.9]
    .venv/bin/python benchmarks/versions.py --stages
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
CHROOT = Path(os.environ.get("DEBIAN13_ROOT", "/var/tmp/fem_cell-debian13"))
KEYS = ("area", "perimeter", "xc")


def _venv_leg(python: Path, out: Path, T: float) -> list[str] | None:
    if not python.exists():
        return None
    return [str(python), "-m", "fem_cell.cli", "run", "demos/scenes/circle.toml", "--set", f"time.T={T}",
            "--out", str(out)]


def _legs(T: float, work: Path) -> dict[str, tuple[list[str] | None, Path, str]]:
    current = Path(os.environ.get("VENV_CURRENT", REPO / ".venv-dolfinx-current"))
    chroot_ok = (CHROOT / ".fem_cell-pkgs").exists() and os.geteuid() == 0
    inner = Path("/tmp/fem_cell_versions")
    return {
        "0.5.2": (_venv_leg(REPO / ".venv" / "bin" / "python", work / "v052", T), work / "v052",
                  "no .venv (make setup)"),
        "0.11": (_venv_leg(current / "bin" / "python", work / "v011", T), work / "v011",
                 f"no {current} (make test-dolfinx-current)"),
        "0.9": ((["bash", str(REPO / ".ci" / "debian13.sh"), "/venv/bin/python", "-m", "fem_cell.cli", "run",
                  "demos/scenes/circle.toml", "--set", f"time.T={T}", "--out", str(inner)] if chroot_ok else None),
                CHROOT / inner.relative_to("/"),
                f"no trixie chroot at {CHROOT} (make test-debian13, as root)"),
    }


def stage_tables(work: Path, legs: list[str]) -> int:
    """bench_fe.py's stage table on each venv leg, back to back (the machine's load then hits both alike)."""
    env = dict(os.environ, PYTHONPATH=str(REPO))
    for name, (cmd, _, missing) in _legs(0.1, work).items():
        if name not in legs or name == "0.9":
            continue
        if cmd is None:
            print(f"DOLFINx {name}: skipped ({missing})")
            continue
        t0 = time.perf_counter()
        r = subprocess.run([cmd[0], "benchmarks/bench_fe.py"], cwd=REPO, env=env, capture_output=True, text=True)
        print(f"== DOLFINx {name} ({cmd[0]}), {time.perf_counter() - t0:.0f} s")
        print(r.stdout if r.returncode == 0 else f"FAILED\n{r.stdout}\n{r.stderr[-3000:]}")
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--T", type=float, default=0.1)
    ap.add_argument("--legs", default="0.5.2,0.11,0.9")
    ap.add_argument("--stages", action="store_true", help="bench_fe.py's stage table on the venv legs instead")
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="fem_cell_versions_"))
    if args.stages:
        return stage_tables(work, args.legs.split(","))
    results = {}
    env = dict(os.environ, PYTHONPATH=str(REPO))  # this tree's fem_cell on every leg
    for name, (cmd, out, missing) in _legs(args.T, work).items():
        if name not in args.legs.split(","):
            continue
        if cmd is None:
            print(f"DOLFINx {name}: skipped ({missing})")
            continue
        shutil.rmtree(out, ignore_errors=True)
        t0 = time.perf_counter()
        r = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if r.returncode != 0:
            print(f"DOLFINx {name}: FAILED (exit {r.returncode})\n{r.stdout[-2000:]}\n{r.stderr[-4000:]}")
            continue
        s = json.loads((out / "summary.json").read_text())
        results[name] = (s, wall)
    if not results:
        print("no DOLFINx leg ran")
        return 1
    print(f"\ncircle scene to T = {args.T} (demos/scenes/circle.toml), fem-cell run on each DOLFINx:\n")
    print("| DOLFINx | Python | gmsh | steps | area | perimeter | xc | wall s |")
    print("|---|---|---|---|---|---|---|---|")
    for name, (s, wall) in results.items():
        v = s.get("versions", {})
        print(f"| {v.get('dolfinx', name)} | {v.get('python', '?')} | {v.get('gmsh', '?')} | {s['steps']} | "
              + " | ".join(f"{s[k]:.12g}" for k in KEYS) + f" | {wall:.0f} |")
    ref_name, (ref, _) = next(iter(results.items()))
    if len(results) > 1:
        print(f"\nrelative differences to DOLFINx {ref_name}:\n")
        print("| DOLFINx | " + " | ".join(KEYS) + " |")
        print("|---" * (1 + len(KEYS)) + "|")
        for name, (s, _) in list(results.items())[1:]:
            print(f"| {name} | " + " | ".join(f"{abs(s[k] - ref[k]) / max(abs(ref[k]), 1e-300):.2e}"
                                              for k in KEYS) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
