# can/codec: frame catalogue, codec, E2E, DBC generator. can/bus: transports.
foreach(part codec bus)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
