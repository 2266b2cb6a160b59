# skid-sim (the simulated low-level controller + platform) and skid-replay (pcap), both built on
# the daemon's glue library skid_daemon (src/daemon).
add_executable(skid-sim ${CMAKE_CURRENT_SOURCE_DIR}/skid_sim.cpp ${CMAKE_CURRENT_SOURCE_DIR}/sim/sim_loop.cpp
               ${CMAKE_CURRENT_SOURCE_DIR}/sim/sim_summary.cpp)
target_link_libraries(skid-sim PRIVATE skid_daemon CLI11::CLI11)
target_include_directories(skid-sim PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/skid_replay.cpp)
  add_executable(skid-replay ${CMAKE_CURRENT_SOURCE_DIR}/skid_replay.cpp)
  target_link_libraries(skid-replay PRIVATE skid_daemon CLI11::CLI11)
endif()
