# can/codec: frame catalogue, codec, E2E, DBC generator. can/bus: transports. can/gw: gateway.
foreach(part codec bus gw)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
