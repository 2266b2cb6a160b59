# skid_app_config: the applications' settings (app_config.hpp), the core's config plus the
# process sections (daemon, simulator), and the datagram key files they name (auth_key.hpp).
# Linked by every program and by DaemonCore; not part of the installed core.
add_library(skid_app_config STATIC app_config.cpp auth_key.cpp)
target_include_directories(skid_app_config PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(skid_app_config PUBLIC skid_core PRIVATE yaml-cpp)
