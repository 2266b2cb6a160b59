# skid-ipopt-bench: per-call cost and quality of the Ipopt real-time iteration
# (docs/ipopt_profile.md);
# skid-ipopt-bench-wall-clock: the same with the daemon's Ipopt clock opt-in (A/B measurements).
if(SKID_WITH_IPOPT)
  add_executable(skid-ipopt-bench main.cpp)
  target_link_libraries(skid-ipopt-bench PRIVATE skid_controller skid_trajectory)
  add_executable(skid-ipopt-bench-wall-clock main.cpp
                 ${PROJECT_SOURCE_DIR}/src/solver/ipopt/wall_clock.cpp)
  target_link_libraries(skid-ipopt-bench-wall-clock PRIVATE skid_controller skid_trajectory)
endif()
