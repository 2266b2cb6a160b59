# The daemon's socket-free tests (tests/daemon/*_test.cpp, linked to skid_daemon): modes, intake,
# allocation, replay. They need the daemon library, which SKID_BUILD_APPS builds: with it OFF the
# group is an explicit, printed opt-out (and a skipped ctest entry says so); with it ON a missing
# target is a configure error.
if(TARGET skid_daemon)
  file(GLOB _daemon_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/daemon/*_test.cpp)
  foreach(src ${_daemon_tests})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE skid_daemon skid_test_support GTest::gtest_main)
    if(name MATCHES "_alloc_test$")
      target_link_libraries(${name} PRIVATE skid_alloc_counter)
    endif()
    if(name STREQUAL "daemon_replay_test")
      target_link_libraries(${name} PRIVATE pcap)  # writes a capture
    endif()
    target_compile_definitions(${name} PRIVATE SKID_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
        SKID_BINARY_DIR="${PROJECT_BINARY_DIR}")
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS daemon)
  endforeach()
elseif(SKID_BUILD_APPS)
  message(FATAL_ERROR "tests/daemon: SKID_BUILD_APPS is ON but the target skid_daemon does not exist")
else()
  skid_test_group_opted_out(daemon "SKID_BUILD_APPS=OFF")
endif()
