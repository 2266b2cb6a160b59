# skid-view, the live view (programs/skid-view, docs/view.md). Label view. The unit tests (no
# sockets), its
# command line (view_cli), and
# clients that are not ours against skid-view fed by a fake Watch daemon (tests/view/
# fake_watch_daemon.py, Debian's python3-grpcio): Python's sockets (bad input), Debian's chromium
# through python3-selenium (the page), npm's @foxglove/ws-protocol (the Foxglove port). The
# process tests are skid_realtime_test (a browser and real-time rates, one at a time) and skip
# with 77 and a message when their tool is missing.
if(TARGET skid-view)
  skid_gtest(view_hub_test.cpp LINKS skid_view LABELS view)
  skid_gtest(view_protocol_test.cpp LINKS skid_view LABELS view)
  add_test(NAME view_cli COMMAND ${SKID_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/view_cli_test.py
                                 $<TARGET_FILE:skid-view>)
  set_tests_properties(view_cli PROPERTIES LABELS view TIMEOUT 120)
  foreach(_t http browser foxglove)
    add_test(NAME view_${_t}
             COMMAND ${SKID_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/view_${_t}_test.py
                     $<TARGET_FILE:skid-view> ${PROJECT_SOURCE_DIR})
    set_tests_properties(view_${_t} PROPERTIES LABELS view TIMEOUT 300 SKIP_RETURN_CODE 77)
    skid_realtime_test(view_${_t})
  endforeach()
elseif(SKID_BUILD_APPS)
  message(FATAL_ERROR "tests/view: SKID_BUILD_APPS is ON but skid-view is missing")
else()
  skid_test_group_opted_out(view "SKID_BUILD_APPS=OFF")
endif()
