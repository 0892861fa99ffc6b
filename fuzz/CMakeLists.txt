# libFuzzer targets (clang only): cmake --preset fuzz && cmake --build --preset fuzz; run them
# with scripts/fuzz. The library itself is instrumented through FLEXDEM_FUZZ in the top level.
foreach(t config state_file checkpoint)
  add_executable(fuzz_${t} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${t}.cpp)
  target_link_libraries(fuzz_${t} PRIVATE flexdem_lib)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
endforeach()
