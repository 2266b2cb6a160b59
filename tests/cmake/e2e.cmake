# End-to-end tests: skid-nmpcd and skid-sim as real processes on 127.0.0.1 (tests/e2e/e2e.py),
# plus the daemon's socket-free unit tests (tests/e2e/daemon_*_test.cpp, linked to skid_daemon).
# Real-time processes: RUN_SERIAL so that they do not compete with other tests for the 2 cores.
if(TARGET skid-nmpcd AND TARGET skid-sim)
  set(_e2e ${CMAKE_CURRENT_SOURCE_DIR}/e2e/e2e.py)
  foreach(scenario config sigterm restart inject stall pose_outage tracking)
    add_test(NAME e2e_${scenario}
             COMMAND ${SKID_PYTHON} ${_e2e} ${scenario} --source-dir ${PROJECT_SOURCE_DIR}
                     --build-dir ${PROJECT_BINARY_DIR})
    set_tests_properties(e2e_${scenario} PROPERTIES TIMEOUT 90 RUN_SERIAL TRUE LABELS e2e)
  endforeach()
endif()

if(TARGET skid_daemon)
  file(GLOB _daemon_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/e2e/daemon_*_test.cpp)
  foreach(src ${_daemon_tests})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE skid_daemon GTest::gtest_main)
    target_link_libraries(${name} PRIVATE pcap)  # the replay test writes a capture
    target_compile_definitions(${name} PRIVATE SKID_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
        SKID_BINARY_DIR="${PROJECT_BINARY_DIR}" SKID_WITH_IPOPT=$<BOOL:${SKID_WITH_IPOPT}>)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS daemon)
  endforeach()
endif()
