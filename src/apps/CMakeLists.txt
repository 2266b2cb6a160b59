# skid_app_config: the applications' settings (src/apps/app_config.hpp), the core's config plus
# the process sections. Linked by skid-nmpcd, skid-sim, skid-replay (through skid_daemon),
# skid-eval and skid-bench; not part of the installed core.
add_library(skid_app_config STATIC app_config.cpp auth_key.cpp)
target_include_directories(skid_app_config PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
    PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(skid_app_config PUBLIC skid_core PRIVATE yaml-cpp)
