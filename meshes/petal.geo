// The paper's seed petal (section 3; fem_cell.shapes.parametric("petal")), as printed:
//   (x, y) = (xc + sqrt(0.455 + 0.15 cos 8u) cos u, yc + sqrt(0.455 + 0.15 sin 8u) sin u),  0 <= u < 2 pi,
// about (xc, yc) = (1.5, 1.5), the default of demos/scenes/petal.toml. One closed Spline (gmsh's interpolating
// Catmull-Rom curve) through N points of the curve at equal steps of u; target triangle size lc. Used by
// tests/test_meshes.py (area and perimeter against the parametric curve) and demos/scenes/petal_geo.toml.
//
// Parameters (ONELAB numbers): gmsh -setnumber N 256 petal.geo -2, or geo_boundary(path, N=256).
DefineConstant[
  xc = {1.5, Name "Parameters/xc"},
  yc = {1.5, Name "Parameters/yc"},
  N = {256, Min 8, Step 1, Name "Parameters/N"},
  lc = {0.05, Min 0, Name "Parameters/lc"}
];

For i In {0 : N - 1}
  u = 2 * Pi * i / N;
  p[i] = newp;
  Point(p[i]) = {xc + Sqrt(0.455 + 0.15 * Cos(8 * u)) * Cos(u), yc + Sqrt(0.455 + 0.15 * Sin(8 * u)) * Sin(u), 0, lc};
EndFor
Spline(1) = {p[], p[0]};
Curve Loop(1) = {1};
Plane Surface(1) = {1};
