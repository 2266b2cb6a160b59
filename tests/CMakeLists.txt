find_package(GTest REQUIRED)
include(GoogleTest)

# The tests, in folders by their ctest label (docs/architecture.md, "Layout"): unit, closedloop,
# daemon, e2e, cli, codec, codegen, fuzz, identify, install, operator, package, plots, record,
# soak, view; support/ holds what several of them share. Every test executable is built into
# build/tests (the scripts run the fuzzers and replays from there).
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})

# tests/support: helpers shared by several tests (header-only, included as "support/<name>")
# and the one allocation counter, an object library so that its replacement malloc / operator
# new always reach the executable. A test sees the core's private headers too (src/).
add_library(skid_test_support INTERFACE)
target_include_directories(skid_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}
                           ${PROJECT_SOURCE_DIR}/src)
add_library(skid_alloc_counter OBJECT support/alloc_counter.cpp)
target_include_directories(skid_alloc_counter PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
add_executable(alloc_counter_test support/alloc_counter_test.cpp)
target_link_libraries(alloc_counter_test PRIVATE skid_alloc_counter Eigen3::Eigen GTest::gtest_main)
gtest_discover_tests(alloc_counter_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS support)

# skid_gtest(<file> LINKS <targets...> LABELS <labels...>): a gtest file as an executable of its
# name, linked to what it tests and the shared support, its cases registered with the labels.
# An *_alloc_test counts allocations with the shared counter.
function(skid_gtest src)
  cmake_parse_arguments(T "" "" "LINKS;LABELS" ${ARGN})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE ${T_LINKS} skid_test_support GTest::gtest_main)
  if(name MATCHES "_alloc_test$")
    target_link_libraries(${name} PRIVATE skid_alloc_counter)
  endif()
  target_compile_definitions(${name} PRIVATE
      SKID_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SKID_BINARY_DIR="${PROJECT_BINARY_DIR}")
  # The backend flag only where the file reads it: the other test files compile the same with
  # and without Ipopt, so the no-ipopt build (tools/run-tests) is ccache hits of the normal one.
  file(STRINGS ${src} _reads_backend_flag REGEX "SKID_WITH_IPOPT" LIMIT_COUNT 1)
  if(_reads_backend_flag)
    target_compile_definitions(${name} PRIVATE SKID_WITH_IPOPT=$<BOOL:${SKID_WITH_IPOPT}>)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${T_LABELS}")
endfunction()

# A gtest file of the daemon (tests/daemon, tests/e2e, tests/cli): linked to the daemon's
# library and skid-replay's engine, labelled daemon.
function(skid_daemon_gtest src)
  skid_gtest(${src} LINKS skid_nmpcd skid_replay LABELS daemon)
endfunction()

# A test group that cannot be built in this configuration is never silently missing: it is
# printed at configure time and registered as one skipped ctest entry that names the reason.
function(skid_test_group_opted_out group reason)
  message(WARNING "tests: the ${group} test group is NOT registered (${reason})")
  add_test(NAME ${group}_tests_opted_out
           COMMAND ${CMAKE_COMMAND} -E echo "${group} tests not built: ${reason}")
  set_tests_properties(${group}_tests_opted_out PROPERTIES LABELS ${group} DISABLED TRUE)
endfunction()

# skid_realtime_test(<tests...>): tests that run skid-nmpcd, skid-sim or a browser as real
# processes at real rates. They take the lock one at a time; a CPU-bound test may run beside one
# (tools/run-tests gives ctest one slot more than the cores for them: docs/daemon.md, "How the
# suite is scheduled").
function(skid_realtime_test)
  set_tests_properties(${ARGN} PROPERTIES RESOURCE_LOCK skid_realtime)
endfunction()

# The long chains first: a fresh clone has no ctest cost data, so ctest starts tests in this
# order. The package build and the real-time chain then run beside each other and beside the
# CPU-bound tests from the start, not alone at the end.
add_subdirectory(package)
add_subdirectory(e2e)
add_subdirectory(soak)
add_subdirectory(view)
add_subdirectory(closedloop)
add_subdirectory(unit)
add_subdirectory(codegen)
add_subdirectory(fuzz)
add_subdirectory(install)
add_subdirectory(plots)
add_subdirectory(codec)
add_subdirectory(daemon)
add_subdirectory(cli)
add_subdirectory(identify)
add_subdirectory(operator)
add_subdirectory(record)
include(sanitize.cmake)
