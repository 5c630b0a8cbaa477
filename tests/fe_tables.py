"""The measured convergence tables of ``docs/fe_solver.md`` that FE tests take their bounds from.

Made by ``python -m fem_cell.fe.verify`` (the disk at rest and the shrinking disk; the flux-free circle's dt ladder
over h: ``--time-h``); a test's bound at a level is ``conftest.table_bound`` of its column, the fitted model at that
level with the table's scatter and a margin.
"""

#: docs/fe_solver.md, ``python -m fem_cell.fe.verify``: the levels h and, per error, its column.
TABLES = {
    "steady P1": ((0.1, 0.05, 0.025, 0.0125), {
        "b_l2": (5.344e-04, 1.412e-04, 3.543e-05, 8.869e-06),
        "flux_max": (8.726e-03, 3.534e-03, 3.903e-03, 9.945e-04),
        "flux_rms": (5.261e-03, 1.653e-03, 8.963e-04, 3.038e-04),
        "flux_int": (6.394e-03, 1.652e-03, 4.131e-04, 1.033e-04)}),
    "steady P2 curved": ((0.1, 0.05, 0.025, 0.0125), {
        "b_l2": (2.170e-06, 2.055e-07, 1.922e-08, 1.699e-09),
        "flux_max": (3.374e-03, 1.038e-03, 2.745e-04, 6.664e-05),
        "flux_rms": (1.833e-03, 4.746e-04, 1.269e-04, 3.148e-05)}),
    "moving P1 BDF1": ((0.1, 0.05, 0.025, 0.0125, 0.00625), {
        "b_l2": (2.371e-03, 1.428e-03, 7.970e-04, 4.207e-04, 2.161e-04),
        "flux_max": (2.325e-01, 1.424e-01, 8.317e-02, 4.422e-02, 2.291e-02)}),
    "moving P2 curved BDF2": ((0.2, 0.1, 0.05, 0.025, 0.0125), {
        "b_l2": (2.171e-03, 5.884e-04, 1.365e-04, 3.293e-05, 8.138e-06),
        "flux_max": (2.082e-01, 5.839e-02, 1.334e-02, 3.242e-03, 7.983e-04)}),
    # ``python -m fem_cell.fe.verify --time-h``: the flux-free circle at T = 0.1, second-order coupling, the dt ladder
    # fem_cell.fe.verify.TIME_DTS at each h: the largest |R difference| between consecutive dt (grid-scale noise,
    # not converging in h), and |err R|, |err xc| against the ODE at the finest dt (the spatial error, O(h^2))
    "flux-free circle dt ladder": ((1 / 15, 1 / 20, 1 / 30, 1 / 45), {
        "dR_max": (4.646e-05, 3.997e-05, 2.760e-05, 3.976e-05),
        "err_R": (7.749e-05, 4.070e-05, 1.093e-05, 2.175e-06),
        "err_xc": (4.081e-05, 1.116e-05, 4.789e-06, 1.713e-06)}),
}
