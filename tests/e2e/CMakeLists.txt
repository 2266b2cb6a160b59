# End-to-end tests: skid-nmpcd and skid-sim as real processes on 127.0.0.1 (tests/e2e/e2e.py),
# plus the tests of the daemon's socket glue (real UDP sockets).
# Real-time processes: skid_realtime_test (one at a time, tests/CMakeLists.txt).
if(TARGET skid-nmpcd AND TARGET skid-sim AND TARGET skid_nmpcd)
  set(_e2e ${CMAKE_CURRENT_SOURCE_DIR}/e2e.py)
  foreach(scenario config sigterm send_fault freeze restart inject stall pose_outage tracking
                   tracking_async daemon_restart sim_freeze impostor auth start_turn_in_place
                   start_gate_heading stop_at_end reload)
    add_test(NAME e2e_${scenario}
             COMMAND ${SKID_PYTHON} ${_e2e} ${scenario} --source-dir ${PROJECT_SOURCE_DIR}
                     --build-dir ${PROJECT_BINARY_DIR})
    set_tests_properties(e2e_${scenario} PROPERTIES TIMEOUT 90 LABELS e2e)
    skid_realtime_test(e2e_${scenario})
  endforeach()
  # Teach (skid-sim under a scripted drive, skid-record listening) and repeat (the daemon on the
  # taught path): two runs of ~45 s.
  add_test(NAME e2e_teach_repeat
           COMMAND ${SKID_PYTHON} ${_e2e} teach_repeat --source-dir ${PROJECT_SOURCE_DIR}
                   --build-dir ${PROJECT_BINARY_DIR})
  set_tests_properties(e2e_teach_repeat PROPERTIES TIMEOUT 200 LABELS e2e)
  skid_realtime_test(e2e_teach_repeat)
  # The recorded SLAM error at 1x and 3x on the circle (docs/estimation.md, "Biased SLAM"): two
  # runs of 60 s.
  add_test(NAME e2e_slam_error
           COMMAND ${SKID_PYTHON} ${_e2e} slam_error --source-dir ${PROJECT_SOURCE_DIR}
                   --build-dir ${PROJECT_BINARY_DIR})
  set_tests_properties(e2e_slam_error PROPERTIES TIMEOUT 240 LABELS e2e)
  skid_realtime_test(e2e_slam_error)
  # The whole loop under stress-ng (rti sync, and Ipopt async where built): ~55 s. Skipped (77)
  # without stress-ng; its own timeouts stop every process well inside TIMEOUT.
  add_test(NAME e2e_under_load
           COMMAND ${SKID_PYTHON} ${_e2e} under_load --source-dir ${PROJECT_SOURCE_DIR}
                   --build-dir ${PROJECT_BINARY_DIR} --with-ipopt $<BOOL:${SKID_WITH_IPOPT}>)
  set_tests_properties(e2e_under_load PROPERTIES TIMEOUT 240 LABELS e2e SKIP_RETURN_CODE 77)
  skid_realtime_test(e2e_under_load)
  # The operator interface end to end with Debian's python3-grpcio as the client: ~45 s.
  add_test(NAME e2e_operator
           COMMAND ${SKID_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/operator_e2e.py
                   --source-dir ${PROJECT_SOURCE_DIR} --build-dir ${PROJECT_BINARY_DIR})
  set_tests_properties(e2e_operator PROPERTIES TIMEOUT 120 LABELS "e2e;operator")
  skid_realtime_test(e2e_operator)
  # skid-view on the real daemon (tests/e2e/view_e2e.py, docs/view.md "Tests"): the page in
  # Debian's chromium (fields against the daemon's Watch stream, the map, the latency of a change
  # of mode; the map's screenshot kept in build/artifacts/), and clients that never read beside
  # npm's @foxglove/ws-protocol. ~25 s each; 77 when chromium / selenium or node / npm is missing.
  if(TARGET skid-view)
    foreach(_scenario browser clients)
      add_test(NAME e2e_view_${_scenario}
               COMMAND ${SKID_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/view_e2e.py ${_scenario}
                       --source-dir ${PROJECT_SOURCE_DIR} --build-dir ${PROJECT_BINARY_DIR})
      set_tests_properties(e2e_view_${_scenario} PROPERTIES TIMEOUT 120 LABELS "e2e;view"
                           SKIP_RETURN_CODE 77)
      skid_realtime_test(e2e_view_${_scenario})
    endforeach()
  endif()
  skid_daemon_gtest(check_config_test.cpp)
  skid_daemon_gtest(daemon_io_test.cpp)
elseif(SKID_BUILD_APPS)
  message(FATAL_ERROR "tests/e2e: SKID_BUILD_APPS is ON but skid-nmpcd, skid-sim or skid_nmpcd is missing")
else()
  skid_test_group_opted_out(e2e "SKID_BUILD_APPS=OFF")
endif()
