# The runtime every program shares (docs/architecture.md, "Layout"); a header here is included
# by its path from programs/ ("runtime/udp.hpp").

# skid_cli: the tools' one command-line convention (tool_cli.hpp: exit codes, bounded numbers,
# writable outputs, config loading, escaped messages). Linked by every installed tool.
add_library(skid_cli STATIC tool_cli.cpp)
target_include_directories(skid_cli PUBLIC ${PROJECT_SOURCE_DIR}/programs)
target_link_libraries(skid_cli PUBLIC skid_app_config CLI11::CLI11)

# skid_summary_json: the programs' --summary-json on nlohmann-json, and the core's records in it
# (core_json.hpp), the same in skid-nmpcd's summary and skid-eval's.
add_library(skid_summary_json STATIC summary_json.cpp core_json.cpp)
target_include_directories(skid_summary_json PUBLIC ${PROJECT_SOURCE_DIR}/programs)
target_link_libraries(skid_summary_json PUBLIC skid_daemon_core skid_metrics skid_protocol
                      nlohmann_json::nlohmann_json)

# skid_runtime: what skid-nmpcd, skid-sim and skid-replay run on: UDP sockets, the clock and
# timer, signals, the log, the config search and address checks, the daemon's packet intake.
add_library(skid_runtime STATIC daemon_io.cpp packet_intake.cpp log.cpp rt.cpp signals.cpp udp.cpp)
target_include_directories(skid_runtime PUBLIC ${PROJECT_SOURCE_DIR}/programs)
target_link_libraries(skid_runtime PUBLIC skid_daemon_core skid_core skid_app_config skid_cli
                      skid_summary_json Threads::Threads)
