find_package(GTest REQUIRED)
include(GoogleTest)

# Every tests/**/test_*.cpp becomes part of one test binary; ctest sees each TEST separately.
file(GLOB_RECURSE FLEXDEM_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
if(FLEXDEM_SOURCE_EXCLUDE)
  list(FILTER FLEXDEM_TEST_SOURCES EXCLUDE REGEX "${FLEXDEM_SOURCE_EXCLUDE}")
endif()
add_executable(flexdem_tests ${FLEXDEM_TEST_SOURCES})
target_link_libraries(flexdem_tests PRIVATE flexdem_lib GTest::gtest GTest::gtest_main)
target_include_directories(flexdem_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_SOURCE_DIR})
target_compile_definitions(flexdem_tests PRIVATE
  FLEXDEM_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  FLEXDEM_BINARY="$<TARGET_FILE:flexdem>")
add_dependencies(flexdem_tests flexdem)
gtest_discover_tests(flexdem_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
# Labels fast, slow, mpi and fuzz by test name (labels.cmake), set once the tests are discovered.
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${CMAKE_CURRENT_SOURCE_DIR}/labels.cmake)
# The layer order of src/'s includes (ARCHITECTURE.md, "Layers"); .ci/run also runs it first.
add_test(NAME check_layers COMMAND ${CMAKE_SOURCE_DIR}/scripts/check-layers)
set_tests_properties(check_layers PROPERTIES LABELS fast)
# GCC 12 reports -W(maybe-)uninitialized inside Eigen's AVX-512 kernels (false positives in system
# headers, surfacing through inlining); they are not ours to fix.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(flexdem_tests PRIVATE -Wno-maybe-uninitialized -Wno-uninitialized)
endif()
