# skid-record (tools/skid-record, Debian python3 + numpy) against taught drives with a known path
# (tests/record/record_test.py writes them): from a capture, and live over loopback UDP.
find_program(SKID_SYS_PYTHON3 /usr/bin/python3)
execute_process(COMMAND /usr/bin/python3 -c "import numpy" RESULT_VARIABLE _skid_numpy_missing
                OUTPUT_QUIET ERROR_QUIET)
if(NOT SKID_SYS_PYTHON3 OR _skid_numpy_missing)
  skid_test_group_opted_out(record "/usr/bin/python3 with python3-numpy not installed")
elseif(NOT TARGET skid-nmpcd OR NOT TARGET skid-eval)
  skid_test_group_opted_out(record "SKID_BUILD_APPS=OFF: no skid-nmpcd / skid-eval for the path")
else()
  foreach(_case capture live)
    add_test(NAME record_${_case}
             COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/record_test.py
                     --case ${_case} --tool ${PROJECT_SOURCE_DIR}/tools/skid-record
                     --daemon $<TARGET_FILE:skid-nmpcd> --eval $<TARGET_FILE:skid-eval>
                     --work ${CMAKE_CURRENT_BINARY_DIR}/record_${_case})
    set_tests_properties(record_${_case} PROPERTIES LABELS record TIMEOUT 120)
  endforeach()
  # The capture case repeats the recorded path in closed loop (skid-eval, a 110 s lap): the
  # sanitizer run leaves it out with the other closed-loop laps (tools/run-tests).
  set_tests_properties(record_capture PROPERTIES LABELS "record;closedloop")
endif()
