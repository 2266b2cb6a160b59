# skid_app_config: the applications' settings (src/apps/app_config.hpp), the core's config plus
# the process sections. Linked by skid-nmpcd, skid-sim, skid-replay (through skid_daemon),
# skid-eval and skid-bench; not part of the installed core.
add_library(skid_app_config STATIC app_config.cpp auth_key.cpp)
target_include_directories(skid_app_config PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
    PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(skid_app_config PUBLIC skid_core PRIVATE yaml-cpp)

# skid_cli: the tools' one command-line convention (tool_cli.hpp: exit codes, bounded numbers,
# writable outputs, config loading, escaped messages). Linked by every installed tool.
find_package(CLI11 REQUIRED)
add_library(skid_cli STATIC tool_cli.cpp)
target_include_directories(skid_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(skid_cli PUBLIC skid_app_config CLI11::CLI11)
