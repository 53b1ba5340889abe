// A strip of width W and length L with a central circular hole of diameter d (gmsh
// .geo, OpenCASCADE kernel, plane stress), lengths in m: the part of
// examples/plate_hole.toml, whose tension K_t is compared with Howland's/Peterson's
// (benchmarks/kt_refine.py).  x from 0 to L, y from -W/2 to W/2, hole centre (L/2, 0).
// Physical groups: "body" (the surface), "left" (the edge x = 0), "right" (x = L) and
// "hole" (the hole's edge).  L = 8 W: the ends are 4 W from the hole, where the
// disturbance the hole makes has decayed.

SetFactory("OpenCASCADE");

DefineConstant[
  width  = {0.05,  Min 0.001, Max 1.0, Name "Parameters/width"},
  hole   = {0.025, Min 0.0001, Max 0.9, Name "Parameters/hole_diameter"},
  length = {0.4,   Min 0.01, Max 10.0, Name "Parameters/length"}
];

Rectangle(1) = {0, -width/2, 0, length, width};
Disk(2) = {length/2, 0, 0, hole/2, hole/2};
BooleanDifference(3) = { Surface{1}; Delete; }{ Surface{2}; Delete; };
Physical Surface("body") = {3};
e = 1e-6 * length;
left() = Curve In BoundingBox{-e, -width, -e, e, width, e};
right() = Curve In BoundingBox{length - e, -width, -e, length + e, width, e};
edge() = Curve In BoundingBox{length/2 - hole/2 - e, -hole/2 - e, -e, length/2 + hole/2 + e, hole/2 + e, e};
Physical Curve("left") = {left()};
Physical Curve("right") = {right()};
Physical Curve("hole") = {edge()};
