# install_no_build_paths: install the build tree into a temporary prefix outside the source and
# build folders and check that the installed tree carries no build path: no installed file (the
# binaries included) contains the source or the build folder, and the installed skid-nmpcd and
# skid-sim, run without --config, read only /etc/skid-nmpc (docs/daemon.md, "Configuration"); the
# links between the installed documents resolve.
# Included by tests/CMakeLists.txt (defines the test) and run by that test with cmake -P. Like
# install_find_package it installs what `all` built, so it needs the whole build finished.
# Release-type builds only: a Debug build's assert() messages and debug info name the sources.
if(CMAKE_SCRIPT_MODE_FILE)
  string(RANDOM LENGTH 8 _tag)
  set(tmp "$ENV{TMPDIR}")
  if(NOT tmp)
    set(tmp /tmp)
  endif()
  set(prefix "${tmp}/skid-install-paths-${_tag}")
  foreach(_dir IN ITEMS "${SRC}" "${BUILD}")
    string(FIND "${prefix}/" "${_dir}/" _at)
    if(_at EQUAL 0)
      message(FATAL_ERROR "install_no_build_paths: ${prefix} lies inside ${_dir}; set TMPDIR")
    endif()
  endforeach()

  function(fail what)
    file(REMOVE_RECURSE "${prefix}")
    message(FATAL_ERROR "install_no_build_paths: ${what}")
  endfunction()

  execute_process(COMMAND "${CMAKE_COMMAND}" --install "${BUILD}" --prefix "${prefix}" --config "${CONFIG}"
                  RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    fail("cmake --install failed (${rc}; build everything first: cmake --build ${BUILD}):\n${err}")
  endif()
  if(NOT EXISTS "${prefix}/bin/skid-nmpcd" OR NOT EXISTS "${prefix}/bin/skid-sim")
    fail("skid-nmpcd or skid-sim is not installed under ${prefix}/bin")
  endif()

  # 1. No installed file names the source or the build folder (grep: 0 found, 1 none, 2 error).
  foreach(_dir IN ITEMS "${SRC}" "${BUILD}")
    execute_process(COMMAND grep -rlF -- "${_dir}" "${prefix}" RESULT_VARIABLE rc OUTPUT_VARIABLE hits)
    if(rc EQUAL 0)
      fail("installed files contain ${_dir}:\n${hits}")
    elseif(NOT rc EQUAL 1)
      fail("grep -r ${prefix} failed (${rc})")
    endif()
    message(STATUS "install_no_build_paths: no installed file contains ${_dir}")
  endforeach()
  file(GLOB_RECURSE _marker "${prefix}/*skid-build-config-dir")
  if(_marker)
    fail("the build-tree config marker is installed: ${_marker}")
  endif()

  # 2. Without --config the installed tools read /etc/skid-nmpc/<tool>.yaml and nothing else:
  #    valid when the system has it, otherwise exit 66 with that path named.
  foreach(_tool skid-nmpcd skid-sim)
    set(_etc "/etc/skid-nmpc/${_tool}.yaml")
    execute_process(COMMAND "${prefix}/bin/${_tool}" --check-config RESULT_VARIABLE rc
                    OUTPUT_VARIABLE out ERROR_VARIABLE err)
    set(_said "exit ${rc}, stdout '${out}', stderr '${err}'")
    foreach(_dir IN ITEMS "${SRC}" "${BUILD}")
      string(FIND "${out}${err}" "${_dir}" _at)
      if(NOT _at EQUAL -1)
        fail("installed ${_tool} --check-config names ${_dir}: ${_said}")
      endif()
    endforeach()
    if(EXISTS "${_etc}")
      if(NOT rc EQUAL 0)
        fail("installed ${_tool} --check-config with ${_etc} present: ${_said}")
      endif()
    else()
      string(FIND "${err}" "${_etc}" _at)
      if(NOT rc EQUAL 66 OR _at EQUAL -1)
        fail("installed ${_tool} --check-config without ${_etc}: expected exit 66 naming it, got ${_said}")
      endif()
    endif()
    message(STATUS "install_no_build_paths: ${_tool} --check-config: ${_said}")
  endforeach()

  # 3. Every link between the installed documents resolves where they are installed.
  set(_doc "${prefix}/share/doc/skid-nmpc")
  execute_process(COMMAND "${PYTHON}" "${SRC}/tests/install/doc_links.py" "${_doc}" README.md docs
                          codegen/README.md
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    fail("links of the installed documentation (exit ${rc}):\n${out}${err}")
  endif()
  message(STATUS "install_no_build_paths: ${out}")
  file(REMOVE_RECURSE "${prefix}")
else()
  set(_cfg "${CMAKE_BUILD_TYPE}")
  if(NOT _cfg)
    set(_cfg Release)
  endif()
  if(_cfg MATCHES "^(Release|MinSizeRel)$" AND TARGET skid-nmpcd AND TARGET skid-sim)
    add_test(NAME install_no_build_paths
             COMMAND ${CMAKE_COMMAND} -DBUILD=${PROJECT_BINARY_DIR} -DSRC=${PROJECT_SOURCE_DIR}
                     -DCONFIG=${_cfg} -DPYTHON=${SKID_PYTHON} -P ${CMAKE_CURRENT_LIST_FILE})
    set_tests_properties(install_no_build_paths PROPERTIES LABELS install TIMEOUT 120)
  elseif(NOT (TARGET skid-nmpcd AND TARGET skid-sim))
    skid_test_group_opted_out(install_no_build_paths "SKID_BUILD_APPS=OFF: no skid-nmpcd / skid-sim")
  else()
    skid_test_group_opted_out(install_no_build_paths "CMAKE_BUILD_TYPE ${_cfg}: Release or MinSizeRel only")
  endif()
endif()
