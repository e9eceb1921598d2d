cmake_minimum_required(VERSION 3.25)
project(tether_hil VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(TETHER_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(TETHER_TSAN "Build with ThreadSanitizer (scripts/test.sh: the threaded parts)" OFF)
option(TETHER_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(TETHER_BENCH "Build Google Benchmark targets" ON)

find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(spdlog REQUIRED)
find_package(GTest REQUIRED)
find_package(CLI11 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(Boost 1.74 REQUIRED)
if(TETHER_BENCH)
  find_package(benchmark REQUIRED)
endif()

# The project's own code: strict warnings, warnings are errors. Third-party headers come
# in through imported targets and are therefore SYSTEM includes.
add_library(tether_warnings INTERFACE)
target_compile_options(tether_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wconversion -Wshadow -Werror)
# gcc's -Wconversion leaves sign conversions out in C++, clang's takes them in: the same warning set
# on both compilers (the sanitizer and fuzz builds are clang, the release build gcc).
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  target_compile_options(tether_warnings INTERFACE -Wno-sign-conversion)
endif()
# Sources include headers by their path from the repository root: "common/params.hpp".
target_include_directories(tether_warnings INTERFACE ${PROJECT_SOURCE_DIR})

if(TETHER_SANITIZE AND TETHER_TSAN)
  message(FATAL_ERROR "TETHER_SANITIZE and TETHER_TSAN cannot be combined")
endif()
if(TETHER_TSAN)
  # -Wno-tsan: gcc cannot instrument std::atomic_thread_fence (the state-file seqlock); every
  # field that seqlock shares is itself a std::atomic, so TSan still sees no plain shared access.
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer -Wno-tsan)
  add_link_options(-fsanitize=thread)
endif()
if(TETHER_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
# The sanitizer and fuzz builds (RelWithDebInfo) keep only line tables: clang's -gline-tables-only,
# gcc's -g1 (the TSan build). ASan/UBSan/TSan/libFuzzer reports still name every frame's function
# and file:line, inlined frames included, at a fraction of full -g's compile and link time (no type
# or variable info: use a Debug build for gdb).
if(TETHER_SANITIZE OR TETHER_FUZZ OR TETHER_TSAN)
  if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    set(_tether_line_tables -gline-tables-only)
  else()
    set(_tether_line_tables -g1)
  endif()
  foreach(lang C CXX)
    string(REGEX REPLACE "(^| )-g( |$)" "\\1${_tether_line_tables}\\2"
      CMAKE_${lang}_FLAGS_RELWITHDEBINFO "${CMAKE_${lang}_FLAGS_RELWITHDEBINFO}")
  endforeach()
endif()
if(TETHER_FUZZ AND NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "TETHER_FUZZ needs clang (CXX=clang++)")
endif()

enable_testing()

# Each area owns its own CMakeLists.txt; an area that does not exist yet is not an error.
foreach(area common can plant firmware sim tests bench fuzz)
  if(EXISTS ${PROJECT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
# Monte Carlo campaigns (tether-mc); its tests (tests/mc) link the target defined here.
add_subdirectory(mc)
