# Smoke test of the soak benchmark (tools/soak): a 10 s run that must exit 0 with every section
# of its report filled. The benchmark itself (an hour) is run by hand. RUN_SERIAL: real-time
# processes (tests/e2e/CMakeLists.txt).
if(TARGET skid-nmpcd AND TARGET skid-sim)
  add_test(NAME soak_smoke
           COMMAND ${SKID_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/soak_smoke.py
                   --source-dir ${PROJECT_SOURCE_DIR} --build-dir ${PROJECT_BINARY_DIR})
  set_tests_properties(soak_smoke PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE LABELS e2e)
endif()
