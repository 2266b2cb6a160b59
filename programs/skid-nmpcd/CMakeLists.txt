# skid-nmpcd: the thin real-time shell around the core (sockets, loop, systemd, signals).
find_package(Threads REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)  # header-only (Debian nlohmann-json3-dev): the summaries
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
pkg_check_modules(PCAP REQUIRED IMPORTED_TARGET libpcap)

# The tools' summary JSON and the core's records in it (also skid-eval's, which needs nothing else
# of this folder).
add_library(skid_summary_json STATIC summary_json.cpp core_json.cpp)
target_include_directories(skid_summary_json PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(skid_summary_json PUBLIC skid_daemon_core skid_metrics skid_protocol nlohmann_json::nlohmann_json)

# Everything but the daemon's main and its systemd side, shared with skid-sim, skid-replay and
# the tests.
file(GLOB daemon_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM daemon_srcs ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp ${CMAKE_CURRENT_SOURCE_DIR}/status.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/summary_json.cpp ${CMAKE_CURRENT_SOURCE_DIR}/core_json.cpp)
add_library(skid_daemon STATIC ${daemon_srcs})
target_include_directories(skid_daemon PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(skid_daemon PUBLIC skid_daemon_core skid_core skid_app_config skid_cli skid_summary_json Threads::Threads PRIVATE PkgConfig::PCAP)

add_executable(skid-nmpcd main.cpp status.cpp)
# The operator interface (src/operator/, gRPC): only the daemon's executable links it.
target_link_libraries(skid-nmpcd PRIVATE skid_daemon skid_operator_daemon CLI11::CLI11 PkgConfig::SYSTEMD)

# The default config of binaries run from the build folder (default_config_path, daemon_io.hpp):
# the source's config/ folder, named in a file beside each executable. It is written only here,
# into the build tree, and no install rule names it, so neither `cmake --install` nor the .deb
# carries a build path; an installed binary reads /etc/skid-nmpc. (A compile definition would
# end up in the installed binary itself.)
set(_dirs "")
foreach(_exe skid-nmpcd skid-sim skid-replay)
  if(TARGET ${_exe})
    get_target_property(_dir ${_exe} BINARY_DIR)  # one file per folder (skid-sim, skid-replay)
    if(NOT _dir IN_LIST _dirs)
      list(APPEND _dirs ${_dir})
      file(GENERATE OUTPUT "$<TARGET_FILE_DIR:${_exe}>/skid-build-config-dir"
           CONTENT "${PROJECT_SOURCE_DIR}/config\n")
    endif()
  endif()
endforeach()
