# Tests of can/codec: catalogue, E2E, SecOC, typed codec, rejections, random frames, DBC.
add_executable(test_can_codec
  catalogue_test.cpp
  e2e_test.cpp
  secoc_test.cpp
  codec_roundtrip_test.cpp
  decode_rejection_test.cpp
  random_frames_test.cpp
  assembler_test.cpp
  names_test.cpp
  wire_value_test.cpp)
target_link_libraries(test_can_codec PRIVATE tether_can_codec GTest::gtest_main)
gtest_discover_tests(test_can_codec TEST_PREFIX "can_codec." DISCOVERY_TIMEOUT 30)

# The committed DBC must equal what the catalogue generates.
add_test(NAME can_codec_dbc_up_to_date
         COMMAND tether_dbc_gen --check ${PROJECT_SOURCE_DIR}/can/tether.dbc)

# Independent cross-check: a small DBC reader in Python decodes frames made by the C++ encoder.
add_executable(can_codec_sample_frames sample_frames_main.cpp)
target_link_libraries(can_codec_sample_frames PRIVATE tether_can_codec)
find_program(TETHER_PYTHON3 NAMES python3 REQUIRED)
add_test(NAME can_codec_dbc_decodes_encoder_frames
         COMMAND ${TETHER_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/dbc_crosscheck.py
                 ${PROJECT_SOURCE_DIR}/can/tether.dbc $<TARGET_FILE:can_codec_sample_frames>)
# Outside test_can_codec's unity batch: in a batch with wire_value_test.cpp or assembler_test.cpp
# after it, gcc 12 (at -O0 as well as -O3) fails
# Codec.PrecomputedCatalogueLimitsEncodeAndDecodeBitForBitLikeComputedOnes: for fault_param's
# binary32 limits gtest's EqHelper::Compare reports failure while `==` on the same two doubles
# (the same bits) is true. Compiled alone it passes. Not yet reduced (README, "The two commands").
set_source_files_properties(codec_roundtrip_test.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
