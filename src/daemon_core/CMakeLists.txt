# The daemon's cycle without I/O (docs/architecture.md): DaemonCore and its parts, the missions it
# tracks, and the closed loop that runs it against the simulated platform in simulated time.
# Every program that controls the platform runs this code: skid-nmpcd and skid-replay on the
# daemon clock, skid-eval, skid-bench and the closed-loop tests in simulated time.
add_library(skid_daemon_core STATIC core.cpp core_state.cpp loop_snapshot.cpp command_shaper.cpp
            mission.cpp gate_summary.cpp closed_loop.cpp)
target_include_directories(skid_daemon_core PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(skid_daemon_core PUBLIC skid_core skid_app_config)
