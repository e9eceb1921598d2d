# tether_can_codec: frame catalogue, typed codec, E2E, SecOC authentication (OpenSSL libcrypto's
# AES-CMAC). No sockets.
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
file(GLOB TETHER_CAN_CODEC_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER TETHER_CAN_CODEC_SOURCES EXCLUDE REGEX ".*/dbc_gen_main\\.cpp$")
add_library(tether_can_codec STATIC ${TETHER_CAN_CODEC_SOURCES})
target_link_libraries(tether_can_codec PUBLIC tether_warnings PRIVATE OpenSSL::Crypto)

# Prints can/tether.dbc from the catalogue (tests/can/codec checks the committed file).
add_executable(tether_dbc_gen dbc_gen_main.cpp)
target_link_libraries(tether_dbc_gen PRIVATE tether_can_codec)
