# skid-sim: the simulated low-level controller and platform as a process (UDP, 1 kHz wheel
# speeds, 20 Hz VSLAM; docs/daemon.md).
add_executable(skid-sim main.cpp sim_loop.cpp sim_summary.cpp)
target_link_libraries(skid-sim PRIVATE skid_runtime skid_version CLI11::CLI11)
