# The daemon's socket-free tests (linked to skid_nmpcd and skid_replay): modes, intake,
# allocation, replay. They need the daemon library, which SKID_BUILD_APPS builds: with it OFF the
# group is an explicit, printed opt-out (and a skipped ctest entry says so); with it ON a missing
# target is a configure error.
if(TARGET skid_nmpcd)
  foreach(_t alloc async clock core estimator_report gate_status intake lifecycle path_guard
             reload replay sender summary_keys)
    skid_daemon_gtest(daemon_${_t}_test.cpp)
  endforeach()
  target_link_libraries(daemon_replay_test PRIVATE pcap)  # writes a capture
elseif(SKID_BUILD_APPS)
  message(FATAL_ERROR "tests/daemon: SKID_BUILD_APPS is ON but the target skid_nmpcd does not exist")
else()
  skid_test_group_opted_out(daemon "SKID_BUILD_APPS=OFF")
endif()
