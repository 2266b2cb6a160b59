# --version and man pages for the installed tools. Included from cmake/install.cmake (after
# every target exists). Each page is generated at build time by help2man from the tool's own
# --help and --version (so the page cannot drift from the flags) and compressed as Debian wants
# (gzip -9n: no name or time stamp, reproducible).
set(SKID_TOOLS skid-nmpcd skid-sim skid-replay skid-eval skid-bench skid-nmpcctl skid-view)
set(SKID_TOOL_SUMMARY_skid-nmpcd "real-time NMPC daemon for a skid-steered platform")
set(SKID_TOOL_SUMMARY_skid-sim "simulated low-level controller and platform over UDP")
set(SKID_TOOL_SUMMARY_skid-replay "replay a pcap of skid-nmpcd's UDP streams offline")
set(SKID_TOOL_SUMMARY_skid-eval "NMPC against the simulated platform in simulated time")
set(SKID_TOOL_SUMMARY_skid-bench "compare the NMPC solver backends in the simulated closed loop")
set(SKID_TOOL_SUMMARY_skid-nmpcctl "command skid-nmpcd over its gRPC operator interface")
set(SKID_TOOL_SUMMARY_skid-view "live view of skid-nmpcd: a web page and a Foxglove WebSocket server")

find_program(SKID_HELP2MAN help2man)
find_program(SKID_GZIP gzip)
if(NOT SKID_HELP2MAN OR NOT SKID_GZIP)
  message(STATUS "help2man or gzip not found (tools/setup installs them): no man pages")
endif()

set(SKID_MAN_PAGES "")
foreach(_exe IN LISTS SKID_TOOLS)
  if(NOT TARGET ${_exe})
    continue()
  endif()
  target_link_libraries(${_exe} PRIVATE skid_version)
  get_target_property(_excluded ${_exe} EXCLUDE_FROM_ALL)
  if(_excluded OR NOT SKID_HELP2MAN OR NOT SKID_GZIP)
    continue()
  endif()
  set(_page "${PROJECT_BINARY_DIR}/man/${_exe}.1")
  add_custom_command(OUTPUT "${_page}.gz"
    COMMAND "${CMAKE_COMMAND}" -E make_directory "${PROJECT_BINARY_DIR}/man"
    COMMAND "${SKID_HELP2MAN}" --no-info --no-discard-stderr --section=1
            "--name=${SKID_TOOL_SUMMARY_${_exe}}" "--output=${_page}" "$<TARGET_FILE:${_exe}>"
    COMMAND "${SKID_GZIP}" -9nf "${_page}"
    DEPENDS ${_exe}
    COMMENT "help2man ${_exe}.1" VERBATIM)
  list(APPEND SKID_MAN_PAGES "${_page}.gz")
endforeach()
if(SKID_MAN_PAGES)
  add_custom_target(man ALL DEPENDS ${SKID_MAN_PAGES})
  install(FILES ${SKID_MAN_PAGES} DESTINATION "${CMAKE_INSTALL_MANDIR}/man1" COMPONENT Runtime)
endif()
