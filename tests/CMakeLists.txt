# Tests mirror the source tree: tests/common for common/, tests/can for can/, ...
include(GoogleTest)
foreach(area common can plant firmware sim scripts integration faults cli)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
# tests/mc: Monte Carlo campaigns (tether-mc) and the Slurm test.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/mc/CMakeLists.txt)
  add_subdirectory(mc)
endif()
