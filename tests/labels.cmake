# The ctest labels of the GoogleTest tests (README, "Tests"), by test name. CTest includes this
# file after the tests that gtest_discover_tests found (TEST_INCLUDE_FILES, tests/CMakeLists.txt),
# with their names in flexdem_tests_TESTS. (gtest_discover_tests' own PROPERTIES cannot carry two
# labels: it passes its arguments on as a flat list, and the second label becomes a property
# name.)
#   slow  over 10 s on the 2-core development VM (ctest --preset ci -j1, 2026-12-25: 12.8 to
#         66 s; every other test took under 7 s). The rest, and check_layers, are fast.
#   mpi   runs mpirun (two ranks; skipped with a message where mpirun is not installed). The
#         MpiLaunch tests only set the variables mpirun would set, so they are not.
#   fuzz  replays the fuzzers' regression corpus (fuzz/corpus/) under the normal build.
# mpi and fuzz come on top of fast or slow. A new test is fast until it is named here.
set(flexdem_slow_tests
  "^BendingExactBeam\\."
  "^BondFailureLattice\\."
  "^CompressionLatticeBeam\\.stress_over_gauge_strain_is_kn_A_over_l_and_the_bending_modulus$"
  "^BendingRandomBeam\\.modulus_is_independent_of_loading_speed_while_quasi_static$"
  "^BendKill\\.(twenty|eight)_sigkills_"
  "^GenerateKill\\.twenty_sigkills_")
set(flexdem_mpi_tests "^BendingStaticMpi\\." "^QuasiStaticLinearSolverMpi\\.")
set(flexdem_fuzz_tests "^FuzzCorpus\\.")

foreach(test IN LISTS flexdem_tests_TESTS)
  set(labels fast)
  foreach(pattern IN LISTS flexdem_slow_tests)
    if(test MATCHES "${pattern}")
      set(labels slow)
    endif()
  endforeach()
  foreach(group mpi fuzz)
    foreach(pattern IN LISTS flexdem_${group}_tests)
      if(test MATCHES "${pattern}")
        list(APPEND labels ${group})
      endif()
    endforeach()
  endforeach()
  set_tests_properties("${test}" PROPERTIES LABELS "${labels}")
endforeach()
