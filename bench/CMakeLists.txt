# Benchmarks per area: bench/physics, bench/can, bench/rig. Built only with TETHER_BENCH.
if(NOT TETHER_BENCH)
  return()
endif()
foreach(part physics can rig)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
# Monte Carlo campaigns (tether-mc): bench/mc.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/mc/CMakeLists.txt)
  add_subdirectory(mc)
endif()
