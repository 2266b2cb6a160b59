find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
add_executable(skid-eval skid_eval.cpp)
# skid_summary_json: src/daemon/summary_json.hpp, the summaries' JSON shared with skid-nmpcd.
target_link_libraries(skid-eval PRIVATE skid_daemon_core skid_core skid_app_config skid_cli skid_summary_json CLI11::CLI11)
file(GLOB extra CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmake/*.cmake)
foreach(f ${extra})
  include(${f})
endforeach()
