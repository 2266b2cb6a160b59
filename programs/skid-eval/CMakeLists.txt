# skid-eval: the daemon's cycle against the simulated plant in simulated time, the paper's table
# (docs/results.md).
add_executable(skid-eval main.cpp)
target_link_libraries(skid-eval PRIVATE skid_daemon_core skid_cli skid_summary_json skid_version
    CLI11::CLI11)
