# skid-replay: a packet capture through the daemon's intake and core, offline (docs/daemon.md,
# "Replay"). skid_replay, the engine, is linked by its tests and the pcap fuzzer too.
add_library(skid_replay STATIC replay.cpp)
target_link_libraries(skid_replay PUBLIC skid_runtime PRIVATE PkgConfig::PCAP)
add_executable(skid-replay main.cpp)
target_link_libraries(skid-replay PRIVATE skid_replay skid_version CLI11::CLI11)
