// The disk of radius R centred at (xc, yc), bounded by four Circle arcs (the exact circle, not a polygon);
// target triangle size lc. It is the reference mesh of the exact-solution tests: the disk at rest
// (fem_cell.fe.exact.radial_steady) and the shrinking disk (fem_cell.fe.exact.ShrinkingDisk), meshed by
// fem_cell.fe.verify through fem_cell.fe.meshing.mesh_geo (tests/test_fe_actin.py, tests/test_fe_coupling.py);
// with its defaults it is also the paper's seed circle (demos/scenes/circle.toml, see circle.geo).
//
// The parameters are ONELAB numbers: gmsh -setnumber R 0.3 disk.geo -2, gmsh.onelab.setNumber("Parameters/R",
// [0.3]) before gmsh.open, or mesh_geo("meshes/disk.geo", 0.05, R=0.3) in fem_cell.
DefineConstant[
  R = {0.5, Min 0, Name "Parameters/R"},
  xc = {0.0, Name "Parameters/xc"},
  yc = {0.0, Name "Parameters/yc"},
  lc = {0.05, Min 0, Name "Parameters/lc"}
];

Point(1) = {xc, yc, 0, lc};
Point(2) = {xc + R, yc, 0, lc};
Point(3) = {xc, yc + R, 0, lc};
Point(4) = {xc - R, yc, 0, lc};
Point(5) = {xc, yc - R, 0, lc};
Circle(1) = {2, 1, 3};
Circle(2) = {3, 1, 4};
Circle(3) = {4, 1, 5};
Circle(4) = {5, 1, 2};
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
