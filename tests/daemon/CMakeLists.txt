# The daemon's socket-free tests (tests/daemon/*_test.cpp, linked to skid_daemon): modes, intake,
# allocation, replay. They need the daemon library, which SKID_BUILD_APPS builds: with it OFF the
# group is an explicit, printed opt-out (and a skipped ctest entry says so); with it ON a missing
# target is a configure error.
if(TARGET skid_daemon)
  file(GLOB _daemon_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/daemon/*_test.cpp)
  foreach(src ${_daemon_tests})
    skid_daemon_gtest(${src})
  endforeach()
elseif(SKID_BUILD_APPS)
  message(FATAL_ERROR "tests/daemon: SKID_BUILD_APPS is ON but the target skid_daemon does not exist")
else()
  skid_test_group_opted_out(daemon "SKID_BUILD_APPS=OFF")
endif()
