# Table-driven malformed-input test of every program's real binary (tests/cli/malformed_cli.py).
# A program whose target is missing is passed as MISSING: the test then fails, naming it.
find_package(Python3 COMPONENTS Interpreter REQUIRED)
set(TETHER_CLI_PROGRAMS tether-sim tether-plant tether-fw tether-cmd tether-gw tether-canutil
    tether-fault tether_dbc_gen)
set(TETHER_CLI_ARGS "")
foreach(p IN LISTS TETHER_CLI_PROGRAMS)
  if(TARGET ${p})
    list(APPEND TETHER_CLI_ARGS "--bin" "${p}=$<TARGET_FILE:${p}>")
  else()
    list(APPEND TETHER_CLI_ARGS "--bin" "${p}=MISSING")
  endif()
endforeach()
# tether-mc is defined after tests/ (top-level add_subdirectory(mc)): named by generator expression.
if(EXISTS ${PROJECT_SOURCE_DIR}/mc/CMakeLists.txt)
  list(APPEND TETHER_CLI_ARGS "--bin" "tether-mc=$<TARGET_FILE:tether-mc>")
endif()
add_test(NAME cli.malformed_arguments_and_configs_fail_cleanly
         COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/malformed_cli.py ${TETHER_CLI_ARGS})
set_tests_properties(cli.malformed_arguments_and_configs_fail_cleanly PROPERTIES TIMEOUT 120 LABELS cli)
