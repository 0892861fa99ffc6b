#pragma once
// The small random beam several tests generate: 931 spheres of the reference PSD in a
// 0.95 mm x 170 um x 170 um beam at solid fraction 0.56 (a beam this thin jams at the reference
// 0.588). A generator config for `flexdem generate`.
namespace flexdem::testing {

inline constexpr const char* kSmallRandomBeamGenerator = R"(
seed = 1
[psd]
kind = "lognormal"
d50_3 = "31 um"
sigma_ln = 0.1
truncate_sigma = 2.5
[specimen]
n = 931
solid_volume = 1.5375e-11
box = ["0.95 mm", "170 um", "170 um"]
shell = "6 um"
)";

}  // namespace flexdem::testing
