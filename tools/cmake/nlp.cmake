# skid-ipopt-bench: per-call cost and quality of the Ipopt real-time iteration (tools/ipopt_profile.md).
add_executable(skid-ipopt-bench ${CMAKE_CURRENT_SOURCE_DIR}/ipopt_bench.cpp)
target_link_libraries(skid-ipopt-bench PRIVATE skid_controller skid_trajectory)
