// libFuzzer entry point for flexdem::fuzz::checkpoint (fuzz/targets.hpp). Built by the "fuzz" preset
// with clang; run by scripts/fuzz.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "targets.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  flexdem::fuzz::checkpoint(std::string_view(reinterpret_cast<const char*>(data), size));
  return 0;
}
