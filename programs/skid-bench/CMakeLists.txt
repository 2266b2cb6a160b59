# skid-bench (tools/skid_bench.cpp): rti vs ipopt cycle time and tracking; not a test.
add_executable(skid-bench ${CMAKE_CURRENT_SOURCE_DIR}/skid_bench.cpp)
target_link_libraries(skid-bench PRIVATE skid_daemon_core skid_core skid_app_config skid_cli CLI11::CLI11)
