// The paper's seed circle (section 3; fem_cell.shapes.parametric("circle")): radius R = 0.5 about the origin,
// the default centre of demos/scenes/circle.toml. The same geometry as disk.geo with its defaults, so it is
// that file; its parameters (R, xc, yc, lc) are disk.geo's.
Include "disk.geo";
