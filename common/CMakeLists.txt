file(GLOB TETHER_COMMON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(tether_common STATIC ${TETHER_COMMON_SOURCES})
# tomlplusplus and spdlog: for common/config.cpp (sim engineer's).
target_link_libraries(tether_common PUBLIC tether_warnings Eigen3::Eigen Boost::headers
  tomlplusplus::tomlplusplus spdlog::spdlog nlohmann_json::nlohmann_json CLI11::CLI11)
