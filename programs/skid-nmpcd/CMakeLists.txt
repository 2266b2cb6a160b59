# skid-nmpcd: the real-time shell around the core (docs/daemon.md): the 1 kHz loop, the solver
# thread, the slow side (log, systemd, watchdog), reload, the summary, and the operator server
# (operator/, gRPC).
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)

# skid_nmpcd: everything of the daemon but its main and its systemd side, linked by its tests.
add_library(skid_nmpcd STATIC control_loop.cpp solver_thread.cpp reload.cpp daemon_summary.cpp
            status_text.cpp)
target_link_libraries(skid_nmpcd PUBLIC skid_runtime)

# The operator server and its pieces; the server's tests link skid_operator without the daemon's
# loop (the mission factory, skid_operator_daemon, is the daemon's).
add_library(skid_operator STATIC operator/operator_server.cpp operator/operator_status.cpp
            operator/mission_source.cpp operator/lease.cpp operator/secret_file.cpp)
target_include_directories(skid_operator PUBLIC ${PROJECT_SOURCE_DIR}/programs)
target_link_libraries(skid_operator PUBLIC skid_operator_proto skid_daemon_core skid_core
    skid_app_config skid_cli Threads::Threads PRIVATE PkgConfig::SODIUM)
add_library(skid_operator_daemon STATIC operator/daemon_mission_factory.cpp)
target_link_libraries(skid_operator_daemon PUBLIC skid_operator skid_nmpcd)

add_executable(skid-nmpcd main.cpp status.cpp)
target_link_libraries(skid-nmpcd PRIVATE skid_nmpcd skid_operator_daemon skid_version
    CLI11::CLI11 PkgConfig::SYSTEMD)
# The daemon binary opts in to the Ipopt wall clock (skid_ipopt_wall_clock, CMakeLists.txt).
if(SKID_WITH_IPOPT)
  target_sources(skid-nmpcd PRIVATE $<TARGET_OBJECTS:skid_ipopt_wall_clock>)
endif()
