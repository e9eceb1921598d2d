# Tests mirror the source tree: tests/common for common/, tests/can for can/, ...
include(GoogleTest)
# Every test executable is a unity build (in every build type: release, ASan/UBSan, TSan): its
# sources compiled as one translation unit, so gtest's, Eigen's and the project's headers are
# parsed, and their templates instantiated and optimised, once per executable instead of once per
# file. 16: the largest test executable's source count (tether_common_tests). The test files of one
# executable therefore share one namespace scope: a helper at file scope carries a per-file name
# (ChecksRig, kGatewayMs, ...), never a name another file of the same executable defines.
# -DTETHER_UNITY_TESTS=OFF compiles each file alone (to check that it includes what it uses).
option(TETHER_UNITY_TESTS "Build the test executables as unity builds" ON)
set(CMAKE_UNITY_BUILD ${TETHER_UNITY_TESTS})
set(CMAKE_UNITY_BUILD_BATCH_SIZE 16)
foreach(area common can plant firmware sim scripts integration faults cli)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
# tests/mc: Monte Carlo campaigns (tether-mc) and the Slurm test.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/mc/CMakeLists.txt)
  add_subdirectory(mc)
endif()
