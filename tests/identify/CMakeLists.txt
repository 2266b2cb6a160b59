# skid-identify (tools/skid-identify, Debian python3 + numpy) against captures of the simulated
# plant with known parameters (tests/identify/make_identify_log.cpp writes them).
find_program(SKID_SYS_PYTHON3 /usr/bin/python3)
execute_process(COMMAND /usr/bin/python3 -c "import numpy" RESULT_VARIABLE _skid_numpy_missing
                OUTPUT_QUIET ERROR_QUIET)
if(NOT SKID_SYS_PYTHON3 OR _skid_numpy_missing)
  skid_test_group_opted_out(identify "/usr/bin/python3 with python3-numpy not installed")
else()
  add_executable(make_identify_log ${CMAKE_CURRENT_SOURCE_DIR}/make_identify_log.cpp)
  target_link_libraries(make_identify_log PRIVATE skid_core skid_test_support pcap)
  foreach(_case default mismatch closed_loop lateral two_pairs same_port)
    add_test(NAME identify_${_case}
             COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/identify_test.py
                     --case ${_case} --generator $<TARGET_FILE:make_identify_log>
                     --tool ${PROJECT_SOURCE_DIR}/tools/skid-identify
                     --work ${CMAKE_CURRENT_BINARY_DIR}/identify_${_case})
    set_tests_properties(identify_${_case} PROPERTIES LABELS "identify;slow" TIMEOUT 300)
  endforeach()
endif()
