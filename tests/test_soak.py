"""The soak of benchmarks/soak.py at 5 000 remeshes: no growth of live MPI communicators, bounded memory."""

import importlib.util

import pytest

from conftest import REPO

pytestmark = [pytest.mark.slow, pytest.mark.fenics]


def _soak_module():
    spec = importlib.util.spec_from_file_location("soak", REPO / "benchmarks" / "soak.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_live_communicators_counts_a_new_one():
    """The communicator count is a measurement: a duplicated communicator adds one, freeing it takes it away."""
    from mpi4py import MPI

    soak = _soak_module()
    n0 = soak.live_communicators()
    c = MPI.COMM_SELF.Dup()
    assert soak.live_communicators() == n0 + 1
    c.Free()
    assert soak.live_communicators() == n0


def test_5000_remeshes_leak_no_communicator_and_little_memory(tmp_path):
    soak = _soak_module()
    samples = soak.soak(5000, 1000, tmp_path, log=lambda m: None)
    g = soak.growth(samples)
    # every step builds a new gmsh mesh, DOLFINx mesh, space and forms: a leak of any of them would add a
    # communicator (or several) per step; the count after the first meshes must stay where it is
    assert g["comm1"] == g["comm0"] and g["comm_max"] == g["comm0"], samples
    assert g["growth_mb"] < soak.TARGET_GROWTH_MB, samples
    assert (tmp_path / "soak.csv").is_file()
