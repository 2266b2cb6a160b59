# The tools' one command-line convention (tests/cli/cli_convention_test.cpp): every installed tool
# run as a process from one table of (tool, arguments, exit code, message). Built after the tools
# it runs. With SKID_BUILD_APPS OFF there are no tools: a printed opt-out.
set(_cli_tools skid-nmpcd skid-sim skid-replay skid-eval skid-bench)
set(_cli_missing "")
foreach(_t ${_cli_tools})
  if(NOT TARGET ${_t})
    list(APPEND _cli_missing ${_t})
  endif()
endforeach()
if(TARGET skid_nmpcd AND NOT _cli_missing)
  skid_daemon_gtest(cli_convention_test.cpp)
  add_dependencies(cli_convention_test ${_cli_tools})
elseif(SKID_BUILD_APPS)
  message(FATAL_ERROR "tests/cli: SKID_BUILD_APPS is ON but ${_cli_missing} or skid_nmpcd is missing")
else()
  skid_test_group_opted_out(cli "SKID_BUILD_APPS=OFF")
endif()
