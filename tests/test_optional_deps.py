"""Without DOLFINx or pyvista the suite still collects: the modules that need them are skipped with the reason."""

import os
import subprocess
import sys
import textwrap

from conftest import OPTIONAL, REPO

#: Put first on sys.path of a child Python: DOLFINx and pyvista look uninstalled (import fails, find_spec None).
HIDE = textwrap.dedent('''
    import importlib.util
    import sys

    HIDDEN = ("dolfinx", "pyvista")
    _find_spec = importlib.util.find_spec


    class _Hide:
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in HIDDEN:
                raise ModuleNotFoundError(f"No module named {name!r}", name=name)
            return None


    def find_spec(name, package=None):
        return None if name.split(".")[0] in HIDDEN else _find_spec(name, package)


    importlib.util.find_spec = find_spec
    sys.meta_path.insert(0, _Hide())
''')


def test_suite_collects_without_dolfinx_and_pyvista(tmp_path):
    (tmp_path / "sitecustomize.py").write_text(HIDE)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp_path), str(REPO), os.environ.get("PYTHONPATH", "")]))
    r = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider", "-m", ""],
                       capture_output=True, text=True, cwd=REPO, env=env, timeout=600)
    out = r.stdout + r.stderr
    assert r.returncode == 0, out[-3000:]
    assert "error" not in out.lower().split("short test summary")[-1], out[-3000:]
    assert "test_fe_stepper.py: " + OPTIONAL["dolfinx"] in out  # skipped, and says why
    assert "tests/test_timeloop.py::" in out  # what does not need them is still collected
