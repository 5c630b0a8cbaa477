"""Forms compiled once per process (keyed by the UFL signature) and bound to each mesh's spaces and data.

0.9+: ``fem.compile_form`` once, ``fem.create_form`` per mesh; 0.5.2, which has neither: its JIT once, and the
form class its own ``fem.form`` builds, per mesh (private names, in the 0.5.2 branch only).
"""

from __future__ import annotations

import logging
from typing import Any, Sequence

from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from .jit import jit_options, quiet_build
from .version import V052, dolfinx

__all__ = ["form", "form_coefficients", "form_constants", "rebind", "CAN_REBIND"]

log = logging.getLogger(__name__)

#: UFL signature -> the form compiled once in this process.
_COMPILED: dict[str, Any] = {}


def _form_mesh(ufl_form: Any):
    """The DOLFINx mesh a UFL form integrates over (from its arguments or coefficients)."""
    for obj in list(ufl_form.arguments()) + list(ufl_form.coefficients()):
        V = obj.ufl_function_space()
        if hasattr(V, "mesh"):
            return V.mesh
    domain = ufl_form.ufl_domain()
    if V052:
        return domain.ufl_cargo()
    # No argument or coefficient (a measure on the mesh only): the domain's cargo is the C++ mesh on 0.9+.
    return dolfinx.mesh.Mesh(domain.ufl_cargo(), domain)


def form(ufl_form: Any):
    """A DOLFINx form of ``ufl_form``, its kernels compiled once per process.

    The compiled form is kept under the UFL signature of ``ufl_form`` (which
    names its structure, elements and integrals, not its data), so the same
    expression on a new mesh only binds the new spaces, coefficients and
    constants to the kernels: on 0.9+ through ``fem.create_form`` of a
    ``fem.compile_form``; on 0.5.2, which has neither, through the form class
    that 0.5.2's own ``fem.form`` builds. :func:`rebind` does the same without
    UFL (not even the signature) for a form made here.

    Parameters
    ----------
    ufl_form : ufl.Form
        A form on one mesh, without subdomain data (``dx``, ``ds`` over all).
    """
    if any(i.subdomain_data() is not None for i in ufl_form.integrals()):
        raise ValueError("dolfinx_compat.form: forms with subdomain data are not supported")
    key = ufl_form.signature()
    compiled = _COMPILED.get(key)
    if compiled is None:
        with quiet_build():
            if V052:
                # 0.5.2: no compile_form; its fem.form compiles through this same call
                compiled = dolfinx.jit.ffcx_jit(MPI.COMM_SELF, ufl_form,
                                                form_compiler_params={"scalar_type": "double"},
                                                jit_params=jit_options())
            else:
                compiled = fem.compile_form(MPI.COMM_SELF, ufl_form,
                                            form_compiler_options={"scalar_type": PETSc.ScalarType},
                                            jit_options=jit_options())
        _COMPILED[key] = compiled
        log.debug("compiled form %s", key[:12])
    coeffs, consts = tuple(ufl_form.coefficients()), tuple(ufl_form.constants())
    spaces = [a.ufl_function_space() for a in ufl_form.arguments()]
    out = _bind(compiled, spaces, coeffs, consts, _form_mesh(ufl_form))
    out._fem_cell_layout = (compiled, coeffs, consts)
    return out


def form_coefficients(fm: Any) -> tuple:
    """The coefficients a form from :func:`form` was made with, in the order :func:`rebind` takes them."""
    return fm._fem_cell_layout[1]


def form_constants(fm: Any) -> tuple:
    """The constants a form from :func:`form` was made with, in the order :func:`rebind` takes them."""
    return fm._fem_cell_layout[2]


def rebind(template: Any, spaces: list, coefficients: Sequence[Any], constants: Sequence[Any], mesh: Any):
    """The compiled kernels of ``template`` (a form from :func:`form`) on other spaces and data.

    No UFL at all: ``coefficients`` and ``constants`` correspond one to one to
    :func:`form_coefficients` / :func:`form_constants` of ``template``, the
    argument ``spaces`` are in argument order, ``mesh`` is the mesh they live on.
    """
    return _bind(template._fem_cell_layout[0], list(spaces), tuple(coefficients), tuple(constants), mesh)


#: :func:`rebind` works on every supported version.
CAN_REBIND = True


def _bind(compiled: Any, spaces: list, coeffs: tuple, consts: tuple, mesh: Any):
    """A form of the compiled kernels on these spaces, coefficients and constants (UFL's canonical order)."""
    if V052:
        return _bind_052(compiled, spaces, coeffs, consts, mesh)
    # Equal signatures: the coefficients and constants correspond in their canonical (count) order.
    cmap = dict(zip(compiled.ufl_form.coefficients(), coeffs))
    kmap = dict(zip(compiled.ufl_form.constants(), consts))
    return fem.create_form(compiled, spaces, mesh, {}, cmap, kmap)


if V052:
    # DOLFINx 0.5.2 has no compile_form/create_form, and its public fem.form hashes the UFL form and looks
    # the module up on disk on every call (benchmarks/bench_forms.py measures both). The kernels compiled
    # once are bound to a new mesh's objects with the class 0.5.2's fem.form itself instantiates.
    _Form052 = type("Form", (fem.forms.FormMetaClass, dolfinx.cpp.fem.Form_float64), {})

    def _bind_052(compiled: Any, spaces: list, coeffs: tuple, consts: tuple, mesh: Any):
        ufcx_form, module, code = compiled
        cpp_coeffs = [coeffs[ufcx_form.original_coefficient_position[i]]._cpp_object
                      for i in range(ufcx_form.num_coefficients)]
        IT = dolfinx.cpp.fem.IntegralType
        subs = {IT.cell: None, IT.exterior_facet: None, IT.interior_facet: None, IT.vertex: None}
        return _Form052(ufcx_form, [V._cpp_object for V in spaces], cpp_coeffs, [c._cpp_object for c in consts],
                        subs, getattr(mesh, "_mesh", mesh), module.ffi, code)
