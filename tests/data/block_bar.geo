// A rectangular bar on a square root block (gmsh .geo, OpenCASCADE kernel), lengths in
// m: the part of tests/study/test_families.py.  The bar runs along x from 0 to length, its
// section is width (y) × height (z); the block (block_length × block_side × block_side)
// sits behind it, x from -block_length to 0.  Sweeping width changes the bar and not
// the block: the part's shape changes non-uniformly.  Physical groups: "body", "root"
// (the block's back face) and "tip" (the bar's end face).

SetFactory("OpenCASCADE");

DefineConstant[
  length       = {0.2,   Min 0.05,  Max 1.0,  Name "Parameters/length"},
  width        = {0.008, Min 0.002, Max 0.025, Name "Parameters/width"},
  height       = {0.012, Min 0.002, Max 0.025, Name "Parameters/height"},
  block_length = {0.01,  Min 0.002, Max 0.05, Name "Parameters/block_length"},
  block_side   = {0.03,  Min 0.026, Max 0.1,  Name "Parameters/block_side"}
];

b = block_length; s = block_side;
Box(1) = {0, -width/2, -height/2, length, width, height};
Box(2) = {-b, -s/2, -s/2, b, s, s};
part() = BooleanUnion{ Volume{1}; Delete; }{ Volume{2}; Delete; };
Physical Volume("body") = {part()};
e = 1e-6;
root() = Surface In BoundingBox{-b - e, -s, -s, -b + e, s, s};
tip() = Surface In BoundingBox{length - e, -s, -s, length + e, s, s};
Physical Surface("root") = {root()};
Physical Surface("tip") = {tip()};
