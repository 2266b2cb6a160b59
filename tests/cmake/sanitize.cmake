# Under -DSKID_SANITIZE=ON (cmake/sanitize.cmake) the allocation-counting tests are not built:
# they replace malloc and operator new, which AddressSanitizer owns. The normal build runs them;
# ctest lists them as <name>_NOT_BUILT here (tools/run-tests excludes those).
if(SKID_SANITIZE)
  foreach(_t rti_alloc_test daemon_alloc_test)
    if(TARGET ${_t})
      set_target_properties(${_t} PROPERTIES EXCLUDE_FROM_ALL ON)
    endif()
  endforeach()
endif()
