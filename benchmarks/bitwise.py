"""Is this tree bit for bit an earlier commit? The circle scene to T = 0.1, FE and FD, on each DOLFINx venv.

A change that is meant to leave the numbers alone (a restructuring, a faster kernel) is checked here:
``fem-cell run demos/scenes/circle.toml --set time.T=0.1`` (and the same with ``--method fd``) on the
earlier commit, exported with ``git archive`` (no worktree registered), and on this tree, with the same
interpreter; then ``diagnostics.csv`` and every array of the final ``checkpoint.npz`` must be equal
(``numpy.array_equal``; NaN equal to NaN). The export is kept in the temporary folder between runs (its
numba cache with it: the first run of a tree compiles its kernels). Extra ``--set`` options go to both runs.

Run::

    .venv/bin/python benchmarks/bitwise.py --base main
    .venv/bin/python benchmarks/bitwise.py --base main --tree HEAD      # a commit, not the working tree
    .venv/bin/python benchmarks/bitwise.py --base main --legs 0.5.2,0.11 --methods fe,fd --T 0.1

Exit code 0 when every leg is equal, 1 otherwise.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
VENVS = {"0.5.2": ".venv", "0.11": ".venv-dolfinx-current"}


def venv_python(leg: str) -> Path:
    """The venv's interpreter, in this tree or (a git worktree) in the main checkout."""
    common = subprocess.run(["git", "rev-parse", "--path-format=absolute", "--git-common-dir"], cwd=REPO,
                            capture_output=True, text=True).stdout.strip()
    for root in (REPO, Path(common).parent if common else REPO):
        python = root / VENVS[leg] / "bin" / "python"
        if python.exists():
            return python
    return REPO / VENVS[leg] / "bin" / "python"


def export(rev: str) -> Path:
    """The tree of ``rev`` in a temporary folder named by its commit (reused when it exists)."""
    sha = subprocess.run(["git", "rev-parse", "--short", rev], cwd=REPO, capture_output=True, text=True,
                         check=True).stdout.strip()
    dest = Path(tempfile.gettempdir()) / f"fem_cell_bitwise_{sha}"
    if not (dest / "fem_cell").is_dir():
        dest.mkdir(parents=True, exist_ok=True)
        archive = subprocess.run(["git", "archive", sha], cwd=REPO, capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", str(dest)], input=archive, check=True)
    return dest


def run(tree: Path, python: Path, method: str, T: float, out: Path, sets: list[str]) -> None:
    """``fem-cell run`` of the circle scene on ``tree``'s code; raises with the log tail on failure."""
    cmd = [str(python), "-m", "fem_cell.cli", "run", "demos/scenes/circle.toml", "--method", method,
           "--set", f"time.T={T}", "--out", str(out)]
    for s in sets:
        cmd += ["--set", s]
    env = dict(os.environ, PYTHONPATH=str(tree))
    r = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} (in {tree}) failed with exit {r.returncode}:\n{r.stderr[-3000:]}")


def compare(a: Path, b: Path) -> list[str]:
    """What differs between two run folders' diagnostics.csv and final checkpoint (empty: bitwise equal)."""
    diffs = []
    if (a / "diagnostics.csv").read_bytes() != (b / "diagnostics.csv").read_bytes():
        diffs.append("diagnostics.csv differs")
    with np.load(a / "checkpoint.npz") as za, np.load(b / "checkpoint.npz") as zb:
        if set(za.files) != set(zb.files):
            diffs.append(f"checkpoint keys differ: {sorted(set(za.files) ^ set(zb.files))}")
        for k in sorted(set(za.files) & set(zb.files)):
            x, y = za[k], zb[k]
            if x.shape != y.shape or not np.array_equal(x, y, equal_nan=x.dtype.kind == "f"):
                diffs.append(f"checkpoint[{k!r}] differs")
    return diffs


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--base", default="main", help="the earlier commit (default main)")
    ap.add_argument("--tree", default=None,
                    help="a commit to compare instead of the working tree (exported like the base, so that "
                         "editing the tree meanwhile does not change the runs)")
    ap.add_argument("--legs", default="0.5.2,0.11", help=f"DOLFINx venvs among {', '.join(VENVS)}")
    ap.add_argument("--methods", default="fe,fd")
    ap.add_argument("--T", type=float, default=0.1)
    ap.add_argument("--set", action="append", default=[], dest="sets", help="a scene override for both runs")
    args = ap.parse_args()
    base = export(args.base)
    tree = export(args.tree) if args.tree else REPO
    work = Path(tempfile.mkdtemp(prefix="fem_cell_bitwise_runs_"))
    failed = False
    for leg in args.legs.split(","):
        python = venv_python(leg)
        if not python.exists():
            print(f"DOLFINx {leg}: skipped (no {python})")
            continue
        for method in args.methods.split(","):
            outs = {}
            for name, code in (("base", base), ("tree", tree)):
                outs[name] = work / f"{leg}_{method}_{name}"
                run(code, python, method, args.T, outs[name], args.sets)
            diffs = compare(outs["base"], outs["tree"])
            failed |= bool(diffs)
            rows = len((outs["tree"] / "diagnostics.csv").read_text().splitlines()) - 1
            verdict = "bitwise equal" if not diffs else "DIFFERENT: " + "; ".join(diffs)
            print(f"DOLFINx {leg}, {method}, T = {args.T}: {args.base} vs {args.tree or 'this tree'}: {verdict} "
                  f"(diagnostics.csv {rows} rows, checkpoint arrays compared; runs in {work})", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
