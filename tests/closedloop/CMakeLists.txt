# The daemon's cycle against the simulated plant in simulated time (run_closed_loop,
# src/daemon_core/closed_loop.hpp): whole laps, minutes in all. Label closedloop.
foreach(_t closedloop_test closedloop_adaptation_test closedloop_direction_test
           closedloop_plants_test closedloop_slam_test)
  skid_gtest(${_t}.cpp LINKS skid_daemon_core LABELS closedloop)
endforeach()
# Its Ipopt laps opt in to the wall clock like the daemon (see tests/unit).
if(SKID_WITH_IPOPT)
  target_sources(closedloop_test PRIVATE $<TARGET_OBJECTS:skid_ipopt_wall_clock>)
endif()
