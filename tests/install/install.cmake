# install_find_package: install the build tree into a temporary prefix, build tests/install/consumer
# (a
# consumer using find_package(skid_nmpc CONFIG) and skid::core) against it, and run it.
# Included by tests/CMakeLists.txt (defines the test) and run by that test with cmake -P.
# It installs what `all` built, so it needs the whole build finished (as in CI: build, then ctest).
if(CMAKE_SCRIPT_MODE_FILE)
  function(run what)
    execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
    if(NOT rc EQUAL 0)
      string(LENGTH "${out}" n)  # stdout's end has a compiler's error; its start is progress
      if(n GREATER 2000)
        math(EXPR from "${n} - 2000")
        string(SUBSTRING "${out}" ${from} -1 out)
        set(out "...${out}")
      endif()
      message(FATAL_ERROR "install_find_package: ${what} failed (${rc}):\n${err}\n${out}")
    endif()
    message(STATUS "install_find_package: ${what} ok")
  endfunction()

  file(REMOVE_RECURSE "${WORK}")
  set(prefix "${WORK}/prefix")
  run("cmake --install (build everything first: cmake --build ${BUILD})"
      "${CMAKE_COMMAND}" --install "${BUILD}" --prefix "${prefix}" --config "${CONFIG}")
  # (lib/ or a multiarch lib/<triplet>/, whatever GNUInstallDirs chose)
  file(GLOB_RECURSE found "${prefix}/skid_nmpcConfig.cmake")
  foreach(f include/skid/model.hpp include/skid/generated/skid_model_gen.h)
    if(NOT EXISTS "${prefix}/${f}")
      set(found "")
    endif()
  endforeach()
  if(NOT found)
    message(FATAL_ERROR "install_find_package: the package config or the headers are not "
                        "installed under ${prefix}")
  endif()
  run("configure tests/install/consumer"
      "${CMAKE_COMMAND}" -S "${SRC}/tests/install/consumer" -B "${WORK}/build" -G "${GENERATOR}"
      "-DCMAKE_BUILD_TYPE=${CONFIG}" "-DCMAKE_CXX_COMPILER=${CXX}"
      "-DCMAKE_PREFIX_PATH=${prefix}" "-DSKID_EXPECTED_PREFIX=${prefix}"
      "-DSKID_EXPECTED_VERSION=${VERSION}")
  run("build tests/install/consumer" "${CMAKE_COMMAND}" --build "${WORK}/build" --config "${CONFIG}")
  run("run the consumer" "${WORK}/build/consumer")
else()
  set(_cfg "${CMAKE_BUILD_TYPE}")
  if(NOT _cfg)
    set(_cfg Release)
  endif()
  add_test(NAME install_find_package
           COMMAND ${CMAKE_COMMAND} -DBUILD=${PROJECT_BINARY_DIR} -DSRC=${PROJECT_SOURCE_DIR}
                   -DWORK=${PROJECT_BINARY_DIR}/install_find_package -DCONFIG=${_cfg}
                   -DVERSION=${PROJECT_VERSION}
                   "-DGENERATOR=${CMAKE_GENERATOR}" -DCXX=${CMAKE_CXX_COMPILER}
                   -P ${CMAKE_CURRENT_LIST_FILE})
  set_tests_properties(install_find_package PROPERTIES LABELS install TIMEOUT 120)
endif()
