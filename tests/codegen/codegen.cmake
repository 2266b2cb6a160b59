# codegen_up_to_date: regenerate the model code into the build dir and fail when any file differs
# from the checked-in codegen/generated (someone edited the generated C or forgot `make codegen`).
# This file is both included by tests/CMakeLists.txt (defines the test) and run by that test in
# CMake script mode (cmake -P) to do the check.
if(CMAKE_SCRIPT_MODE_FILE)
  file(REMOVE_RECURSE "${OUT}")
  file(MAKE_DIRECTORY "${OUT}")
  execute_process(COMMAND "${PYTHON}" "${SRC}/codegen/generate.py" --out "${OUT}"
                  RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "codegen/generate.py failed (${rc}) with ${PYTHON}")
  endif()
  file(GLOB fresh RELATIVE "${OUT}" "${OUT}/*")
  file(GLOB checked RELATIVE "${SRC}/codegen/generated" "${SRC}/codegen/generated/*")
  list(SORT fresh)
  list(SORT checked)
  if(NOT fresh STREQUAL checked)
    message(FATAL_ERROR "codegen/generated holds [${checked}] but generate.py writes [${fresh}]")
  endif()
  set(stale "")
  foreach(f ${fresh})
    execute_process(COMMAND "${CMAKE_COMMAND}" -E compare_files
                            "${OUT}/${f}" "${SRC}/codegen/generated/${f}" RESULT_VARIABLE differs)
    if(NOT differs EQUAL 0)
      list(APPEND stale "${f}")
    endif()
  endforeach()
  if(stale)
    message(FATAL_ERROR "codegen/generated is stale: ${stale} differ from a fresh run "
            "(compare with ${OUT}); run `cmake --build <build> --target codegen`")
  endif()
  message(STATUS "codegen/generated is up to date")
else()
  add_test(NAME codegen_up_to_date
           COMMAND ${CMAKE_COMMAND} -DPYTHON=${SKID_PYTHON} -DSRC=${PROJECT_SOURCE_DIR}
                   -DOUT=${PROJECT_BINARY_DIR}/codegen_check -P ${CMAKE_CURRENT_LIST_FILE})
  set_tests_properties(codegen_up_to_date PROPERTIES LABELS codegen TIMEOUT 120)
endif()
