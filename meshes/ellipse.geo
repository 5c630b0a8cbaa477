// The paper's seed ellipse (section 3; fem_cell.shapes.parametric("ellipse")): semi-axes a along x and b
// along y about (xc, yc), the defaults of demos/scenes/ellipse.toml (a = 0.4, b = 0.7 at the origin). Four
// quarter arcs of gmsh's Ellipse primitive (the exact curve); target triangle size lc. Used by
// tests/test_meshes.py (area and perimeter against the parametric curve) and demos/demo_cell_fe.py.
//
// Parameters (ONELAB numbers): gmsh -setnumber a 0.5 ellipse.geo -2, or mesh_geo(path, size, a=0.5).
DefineConstant[
  a = {0.4, Min 0, Name "Parameters/a"},
  b = {0.7, Min 0, Name "Parameters/b"},
  xc = {0.0, Name "Parameters/xc"},
  yc = {0.0, Name "Parameters/yc"},
  lc = {0.05, Min 0, Name "Parameters/lc"}
];

// the arcs join at u = pi/6 + k pi/2, off the axes: gmsh finds an end point's angle by an arc cosine, which
// at an axis (cos u = +-1) loses half the digits (the arcs would not meet, by 1e-8), and fits the semi-axes
// through the two end points (which therefore must not be mirror images, as at pi/4 + k pi/2)
Point(1) = {xc, yc, 0, lc};
For k In {0 : 3}
  Point(2 + k) = {xc + a * Cos(Pi / 6 + k * Pi / 2), yc + b * Sin(Pi / 6 + k * Pi / 2), 0, lc};
EndFor
// the third point of an Ellipse lies on the major axis
If (b > a)
  Point(6) = {xc, yc + b, 0, lc};
Else
  Point(6) = {xc + a, yc, 0, lc};
EndIf
For k In {0 : 3}
  Ellipse(1 + k) = {2 + k, 1, 6, 2 + (k + 1) % 4};
EndFor
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
