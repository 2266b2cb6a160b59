# Smoke test of the soak benchmark (tools/soak): a 10 s run that must exit 0 with every section
# of its report filled. The benchmark itself (an hour) is run by hand. Real-time
# processes: skid_realtime_test (tests/CMakeLists.txt).
if(TARGET skid-nmpcd AND TARGET skid-sim)
  add_test(NAME soak_smoke
           COMMAND ${SKID_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/soak_smoke.py
                   --source-dir ${PROJECT_SOURCE_DIR} --build-dir ${PROJECT_BINARY_DIR})
  set_tests_properties(soak_smoke PROPERTIES TIMEOUT 120 LABELS e2e)
  skid_realtime_test(soak_smoke)
endif()
