file(GLOB TETHER_COMMON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(tether_common STATIC ${TETHER_COMMON_SOURCES})
# tomlplusplus and spdlog: for common/config.cpp (sim engineer's).
target_link_libraries(tether_common PUBLIC tether_warnings Eigen3::Eigen Boost::headers
  tomlplusplus::tomlplusplus spdlog::spdlog nlohmann_json::nlohmann_json CLI11::CLI11)
# NLopt (Debian libnlopt-dev, C API) for the planner's energy and power-limit objectives
# (common/plan_opt.hpp).
find_path(TETHER_NLOPT_INCLUDE_DIR nlopt.h REQUIRED)
find_library(TETHER_NLOPT_LIBRARY nlopt REQUIRED)
target_include_directories(tether_common SYSTEM PUBLIC ${TETHER_NLOPT_INCLUDE_DIR})
target_link_libraries(tether_common PUBLIC ${TETHER_NLOPT_LIBRARY})
