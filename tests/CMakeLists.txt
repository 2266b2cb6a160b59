find_package(GTest REQUIRED)
include(GoogleTest)

# tests/support: helpers shared by several tests (header-only) and the one allocation counter,
# an object library so that its replacement malloc / operator new always reach the executable.
add_library(skid_test_support INTERFACE)
target_include_directories(skid_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/support)
add_library(skid_alloc_counter OBJECT support/alloc_counter.cpp)
target_include_directories(skid_alloc_counter PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
add_executable(alloc_counter_test support/alloc_counter_test.cpp)
target_link_libraries(alloc_counter_test PRIVATE skid_alloc_counter Eigen3::Eigen GTest::gtest_main)
gtest_discover_tests(alloc_counter_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS support)

# Every tests/<module>_test.cpp or tests/<module>_<what>_test.cpp becomes an executable
# linked to skid_<module>; closedloop_* tests link the daemon's core, the others the whole core.
file(GLOB test_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
# Without Ipopt: the files whose tests all need the Ipopt backend are left out; the Ipopt cases
# of mixed files are compiled out by SKID_WITH_IPOPT.
set(SKID_IPOPT_ONLY_TESTS solver_test.cpp rti_test.cpp controller_test.cpp)
set(SKID_IPOPT_ONLY_TEST_NAMES solver_test rti_test controller_test)
if(NOT SKID_WITH_IPOPT)
  foreach(f ${SKID_IPOPT_ONLY_TESTS})
    list(REMOVE_ITEM test_srcs ${CMAKE_CURRENT_SOURCE_DIR}/${f})
  endforeach()
  message(STATUS "SKID_WITH_IPOPT=OFF: not registering ${SKID_IPOPT_ONLY_TESTS} and the Ipopt "
                 "cases of closedloop_test and daemon_alloc_test")
endif()
foreach(src ${test_srcs})
  get_filename_component(name ${src} NAME_WE)
  string(REGEX REPLACE "_.*$" "" module ${name})
  add_executable(${name} ${src})
  if(TARGET skid_${module})
    target_link_libraries(${name} PRIVATE skid_${module} GTest::gtest_main)
  elseif(module STREQUAL "closedloop")  # the daemon's cycle against the plant (closed_loop.hpp)
    target_link_libraries(${name} PRIVATE skid_daemon_core GTest::gtest_main)
  else()
    target_link_libraries(${name} PRIVATE skid_core GTest::gtest_main)
  endif()
  target_link_libraries(${name} PRIVATE skid_test_support)
  if(name MATCHES "_alloc_test$")  # every no-allocation test counts with the shared counter
    target_link_libraries(${name} PRIVATE skid_alloc_counter)
  endif()
  target_compile_definitions(${name} PRIVATE
      SKID_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SKID_BINARY_DIR="${PROJECT_BINARY_DIR}"
      SKID_WITH_IPOPT=$<BOOL:${SKID_WITH_IPOPT}>)
  # Ipopt's own timing costs ~20 % of a call (far more on a loaded machine): the Ipopt test
  # executables opt in to the wall clock like the daemon, so their run times stay as they were.
  if(SKID_WITH_IPOPT AND (name IN_LIST SKID_IPOPT_ONLY_TEST_NAMES OR name STREQUAL closedloop_test))
    target_sources(${name} PRIVATE $<TARGET_OBJECTS:skid_ipopt_wall_clock>)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${module})
endforeach()

# A gtest file of the daemon (tests/daemon, tests/e2e): linked to skid_daemon, labelled daemon.
function(skid_daemon_gtest src)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE skid_daemon skid_test_support GTest::gtest_main)
  if(name MATCHES "_alloc_test$")
    target_link_libraries(${name} PRIVATE skid_alloc_counter)
  endif()
  if(name STREQUAL "daemon_replay_test")
    target_link_libraries(${name} PRIVATE pcap)  # writes a capture
  endif()
  target_compile_definitions(${name} PRIVATE SKID_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
      SKID_BINARY_DIR="${PROJECT_BINARY_DIR}" SKID_WITH_IPOPT=$<BOOL:${SKID_WITH_IPOPT}>)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS daemon)
endfunction()

# A test group that cannot be built in this configuration is never silently missing: it is
# printed at configure time and registered as one skipped ctest entry that names the reason.
function(skid_test_group_opted_out group reason)
  message(WARNING "tests: the ${group} test group is NOT registered (${reason})")
  add_test(NAME ${group}_tests_opted_out
           COMMAND ${CMAKE_COMMAND} -E echo "${group} tests not built: ${reason}")
  set_tests_properties(${group}_tests_opted_out PROPERTIES LABELS ${group} DISABLED TRUE)
endfunction()

# Extra tests that are not plain gtest files (codegen check, end-to-end with processes, ...).
file(GLOB extra CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmake/*.cmake)
foreach(f ${extra})
  include(${f})
endforeach()
