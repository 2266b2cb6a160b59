# skid-bench: both solver backends on the daemon's cycle, cycle time and tracking (docs/results.md);
# a benchmark, not a test.
add_executable(skid-bench main.cpp)
target_link_libraries(skid-bench PRIVATE skid_daemon_core skid_cli skid_version CLI11::CLI11)
