"""Every demo script runs in its short mode (CI=1), as the DOLFINx demos are tested."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

DEMOS = sorted((Path(__file__).resolve().parent.parent / "demos").glob("demo_*.py"))


@pytest.mark.parametrize("demo", DEMOS, ids=[d.stem for d in DEMOS])
def test_demo_runs_short(demo, tmp_path):
    env = {**os.environ, "CI": "1", "MPLBACKEND": "Agg"}
    r = subprocess.run([sys.executable, str(demo)], cwd=tmp_path, env=env, capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, f"{demo.name} failed:\n{r.stdout[-2000:]}\n{r.stderr[-4000:]}"
    written = [p for p in tmp_path.rglob("*") if p.suffix in (".png", ".csv", ".json", ".md", ".pvd", ".xdmf")]
    assert written, f"{demo.name} wrote no outputs"
    assert any(p.suffix == ".png" for p in written), f"{demo.name} wrote no PNG"
