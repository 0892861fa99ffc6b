#pragma once
// A bend config of a jittered lattice beam (41 x 5 x 5 spheres; the jitter leaves no two bonds
// at the same failure ratio) with a normal spread of strengths about 15 MPa, bent to fracture by
// the static solver in a second or two: the CLI tests of static fracture share it.
namespace flexdem::testing {

constexpr const char* kStaticFractureBeam = R"(
[specimen]
source = "lattice"
[lattice]
n = [41, 5, 5]
jitter = 0.02
[strength]
distribution = "normal"
sigma_c = "15 MPa"
tau_c = "15 MPa"
cv = 0.1
[test]
span = "1.1 mm"
dz_max = "5 um"
fit_window = [0.02, 0.1]
increments = 4
solver = "static"
)";

}  // namespace flexdem::testing
