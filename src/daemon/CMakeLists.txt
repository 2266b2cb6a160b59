# skid-nmpcd: the thin real-time shell around the core (sockets, loop, systemd, signals).
find_package(Threads REQUIRED)
find_package(CLI11 REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
pkg_check_modules(PCAP REQUIRED IMPORTED_TARGET libpcap)

# Everything but main.cpp, shared with skid-sim, skid-replay and the tests.
file(GLOB daemon_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM daemon_srcs ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
add_library(skid_daemon STATIC ${daemon_srcs})
target_include_directories(skid_daemon PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(skid_daemon PUBLIC skid_core skid_app_config Threads::Threads PRIVATE PkgConfig::PCAP)

add_executable(skid-nmpcd main.cpp)
target_link_libraries(skid-nmpcd PRIVATE skid_daemon CLI11::CLI11 PkgConfig::SYSTEMD)
target_compile_definitions(skid_daemon PRIVATE SKID_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
