"""The FE default before and after: one earlier commit against this tree, in one run, on one core.

Absolute times move between machines and between days on one machine, so a target set in milliseconds on
the machine of an earlier measurement is checked here as a ratio: this tree's time over the earlier
commit's, both measured in the same run, interleaved. Two measurements for each tree:

1. ``bench_fe.py``'s stage table at mesh size 0.05 over 90 steps (CPU ms per step; each tree its own
   bench_fe), and
2. the settled-state run of ``fem-cell study work-precision``: the circle scene in the 3 x 3 window that
   follows it, to T = 1.5, with the FE defaults of each tree (CPU s of the child process, and the error of
   its mean area, perimeter and speed over t in [1, 1.5] against the traveling domain's fixed point,
   computed once by this tree).

The earlier commit is exported with ``git archive`` into a temporary folder (no worktree is registered) and
run with the same interpreter, so both trees use the same DOLFINx, gmsh and numba: run it from the 0.5.2
venv (the earlier code may not know newer DOLFINx). Each tree makes one short run first, so that numba's
compilation into that tree's cache is not timed.

Run::

    .venv/bin/python benchmarks/bench_before_after.py                       # base 1c58392, 4 rounds
    .venv/bin/python benchmarks/bench_before_after.py --base REV --rounds 2
    taskset -c 1 .venv/bin/python benchmarks/bench_before_after.py          # on a core of its own

``--then-ms`` and ``--then-s`` are the base's figures as measured on the machine where the targets were
set (default: the stage table's 22.9 ms per step and the settled run's 17 s); the table scales them by the
measured ratios to "this tree on that machine".
"""

from __future__ import annotations

import argparse
import importlib
import os
import resource
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

#: The commit at which the performance targets were set (the FE default measured at 22.9 ms per step in
#: bench_fe's stage table at mesh 0.05 and 16-18 s for the settled circle run).
DEFAULT_BASE = "1c58392"

#: One stage-table row at mesh size 0.05, printed as the last line (the tree's own bench_fe.stage_table),
#: over 90 steps: a longer sample than bench_fe's 30, since the ratio of two short timings is noisier than either.
STAGE_SNIPPET = """
STEPS = 90
import importlib.util, sys
sys.argv = sys.argv[:1]
spec = importlib.util.spec_from_file_location("bench_fe", "benchmarks/bench_fe.py")
m = importlib.util.module_from_spec(spec); spec.loader.exec_module(m)
print(m.stage_table(sizes=(0.05,), steps=STEPS))
"""


def export_tree(rev: str, dest: Path) -> Path:
    """The files of commit ``rev`` in ``dest`` (``git archive``)."""
    dest.mkdir(parents=True, exist_ok=True)
    archive = dest.with_suffix(".tar")
    res = subprocess.run(["git", "-C", str(REPO), "archive", "--format=tar", "-o", str(archive), rev],
                         capture_output=True, text=True)
    if res.returncode != 0:
        raise SystemExit(f"bench_before_after: cannot export commit {rev!r} from {REPO} ({res.stderr.strip()}); "
                         "a shallow clone may lack it: `git fetch --unshallow`, or pass --base REV")
    with tarfile.open(archive) as tar:
        tar.extractall(dest)
    archive.unlink()
    return dest


def _child(tree: Path, args: list[str]) -> tuple[subprocess.CompletedProcess, float]:
    """Run ``python args`` in ``tree`` with that tree first on the path; (result, child CPU s)."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    res = subprocess.run([sys.executable, *args], cwd=tree, env=env, capture_output=True, text=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if res.returncode != 0:
        raise RuntimeError(f"{tree}: {' '.join(args[:3])} failed:\n{res.stderr[-2000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return res, cpu


def stage_cpu_ms(tree: Path) -> float:
    """CPU ms per step of the tree's stage table at mesh 0.05."""
    res, _ = _child(tree, ["-c", STAGE_SNIPPET])
    lines = [ln for ln in res.stdout.splitlines() if ln.startswith("|")]
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    row = [c.strip() for c in lines[-1].strip("|").split("|")]
    return float(row[header.index("CPU ms/step")])


def settled_args(extent: list[float], T: float, out: Path) -> list[str]:
    """The CLI run of the work-precision study's settled scene with the tree's defaults."""
    ext = "[" + ",".join(f"{v:.12g}" for v in extent) + "]"
    return ["-m", "fem_cell.cli", "run", "demos/scenes/circle.toml", "--set", f"grid.extent={ext}",
            "--set", "grid.follow=true", "--set", f"time.T={T:g}", "--set", f"output.every={T:g}",
            "--set", "output.fields=false", "--set", "output.plots=false", "--out", str(out)]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--base", default=DEFAULT_BASE, help="the earlier commit (default %(default)s)")
    ap.add_argument("--rounds", type=int, default=4, help="interleaved rounds of both trees (default 4)")
    ap.add_argument("--then-ms", type=float, default=22.9, help="the base's ms/step on the targets' machine")
    ap.add_argument("--then-s", type=float, default=17.0, help="the base's settled run, s, on that machine")
    ap.add_argument("--out", type=Path, default=None, help="keep the runs here (default: a temporary folder)")
    a = ap.parse_args(argv)
    if a.rounds < 1:
        ap.error(f"--rounds must be at least 1, got {a.rounds}")

    sys.path.insert(0, str(REPO))
    from fem_cell.scene import load_scene

    wp = importlib.import_module("fem_cell.studies.work_precision")
    base_scene = wp.settled_scene(load_scene(str(REPO / "demos/scenes/circle.toml"), []))
    extent, T = list(base_scene["grid.extent"]), float(base_scene["time.T"])

    with tempfile.TemporaryDirectory(prefix="fem_cell_before_after_") as tmp:
        out = a.out or Path(tmp) / "runs"
        out.mkdir(parents=True, exist_ok=True)
        ref = wp._traveling_reference(base_scene, out / "reference", quick=False)
        trees = {"base": export_tree(a.base, Path(tmp) / "base"), "this tree": REPO}
        for name, tree in trees.items():  # numba compiles into each tree's cache: not timed
            _child(tree, settled_args(extent, 0.05, out / f"warm-{name.replace(' ', '_')}"))
        ms = {name: [] for name in trees}
        cpu = {name: [] for name in trees}
        err: dict[str, dict[str, float]] = {}
        for r in range(a.rounds):
            for name, tree in trees.items():
                ms[name].append(stage_cpu_ms(tree))
                run_dir = out / f"{name.replace(' ', '_')}-{r}"
                _, c = _child(tree, settled_args(extent, T, run_dir))
                cpu[name].append(c)
                st = wp.settled_state(run_dir / "diagnostics.csv", "fe", wp.SETTLED_FROM)
                err[name] = {q: st[q] / ref[q] - 1.0 for q in wp.SETTLED_QUANTITIES}
                print(f"- round {r + 1}, {name}: {ms[name][-1]:.1f} CPU ms/step, settled run {c:.1f} CPU s",
                      flush=True)

    rev = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"], capture_output=True,
                         text=True).stdout.strip()
    ratio_ms = [n / b for n, b in zip(ms["this tree"], ms["base"])]
    ratio_s = [n / b for n, b in zip(cpu["this tree"], cpu["base"])]
    lines = ["", f"base {a.base} against this tree ({rev}), {a.rounds} interleaved rounds, "
             f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}", "",
             "| | base | this tree | ratio of means (per round) | base on the targets' machine | this tree there |",
             "|---|---|---|---|---|---|"]

    def row(label, b, n, r, then):
        span = lambda v, f: f"{min(v):{f}}-{max(v):{f}}" if len(v) > 1 else f"{v[0]:{f}}"
        mean = sum(n) / sum(b)  # the ratio of the means; the per-round ratios in brackets
        lines.append(f"| {label} | {span(b, '.1f')} | {span(n, '.1f')} | {mean:.3f} ({span(r, '.2f')}) | {then:g} | "
                     f"{then * mean:.1f} ({span([then * x for x in r], '.1f')}) |")

    row("stage table, CPU ms/step (mesh 0.05)", ms["base"], ms["this tree"], ratio_ms, a.then_ms)
    row("settled circle run, CPU s", cpu["base"], cpu["this tree"], ratio_s, a.then_s)
    lines += ["", "| settled error against the fixed point | " + " | ".join(wp.SETTLED_QUANTITIES) + " | max |",
              "|---" * (len(wp.SETTLED_QUANTITIES) + 2) + "|"]
    for name, e in err.items():
        lines.append(f"| {name} | " + " | ".join(f"{100 * e[q]:+.3f} %" for q in wp.SETTLED_QUANTITIES)
                     + f" | {100 * max(abs(v) for v in e.values()):.3f} % |")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
