# Project version and git revision for every tool's --version, fixed at configure time in a
# generated header (build tree: generated/skid_version.hpp). Outside a git checkout (a source
# tarball, a Debian source package) the revision is "unknown" unless -DSKID_GIT_REVISION=... is
# given.
set(SKID_GIT_REVISION "" CACHE STRING "git revision for --version (empty: ask git at configure)")
set(_skid_rev "${SKID_GIT_REVISION}")
if(_skid_rev STREQUAL "")
  find_package(Git QUIET)
  if(GIT_FOUND)
    execute_process(COMMAND "${GIT_EXECUTABLE}" -C "${PROJECT_SOURCE_DIR}" rev-parse --show-toplevel
                    OUTPUT_VARIABLE _skid_top RESULT_VARIABLE _skid_rc ERROR_QUIET
                    OUTPUT_STRIP_TRAILING_WHITESPACE)
    # Only this project's own checkout counts (not a parent directory's repository).
    if(_skid_rc EQUAL 0 AND _skid_top STREQUAL "${PROJECT_SOURCE_DIR}")
      execute_process(COMMAND "${GIT_EXECUTABLE}" -C "${PROJECT_SOURCE_DIR}" describe --always
                              --dirty --abbrev=12
                      OUTPUT_VARIABLE _skid_rev ERROR_QUIET OUTPUT_STRIP_TRAILING_WHITESPACE)
    endif()
  endif()
endif()
if(_skid_rev STREQUAL "")
  set(_skid_rev "unknown")
endif()
set(SKID_GIT_REVISION_RESOLVED "${_skid_rev}")
configure_file("${CMAKE_CURRENT_LIST_DIR}/skid_version.hpp.in"
               "${PROJECT_BINARY_DIR}/generated/skid_version.hpp" @ONLY)
add_library(skid_version INTERFACE)
target_include_directories(skid_version INTERFACE "${PROJECT_BINARY_DIR}/generated")
