# Under -DSKID_SANITIZE=ON (cmake/sanitize.cmake) some tests are not built: the allocation
# counters replace malloc and operator new, which AddressSanitizer owns, and the closed-loop laps
# take many minutes there (tools/run-tests does not run them in that build anyway). The normal
# build runs all of them; ctest lists these as <name>_NOT_BUILT here (run-tests excludes those).
if(SKID_SANITIZE)
  foreach(_t alloc_counter_test rti_alloc_test daemon_alloc_test closedloop_test
             closedloop_plants_test closedloop_direction_test closedloop_adaptation_test
             closedloop_slam_test)
    if(TARGET ${_t})
      set_target_properties(${_t} PROPERTIES EXCLUDE_FROM_ALL ON)
    endif()
  endforeach()
endif()
