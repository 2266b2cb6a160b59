# The programs (docs/architecture.md, "Layout"): one folder each, and runtime/, what they share
# (sockets, clocks, signals, logs, the command-line convention, summary JSON). Every executable
# is built into build/bin, where the scripts, the tests and the docs find it.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
find_package(Threads REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)  # header-only (Debian nlohmann-json3-dev): the summaries
pkg_check_modules(PCAP REQUIRED IMPORTED_TARGET libpcap)

add_subdirectory(runtime)
add_subdirectory(operator_api)
add_subdirectory(skid-nmpcd)
add_subdirectory(skid-replay)
add_subdirectory(skid-sim)
add_subdirectory(skid-eval)
add_subdirectory(skid-bench)
add_subdirectory(skid-nmpcctl)
add_subdirectory(skid-view)
add_subdirectory(estimator-bench)
add_subdirectory(skid-ipopt-bench)

# The default config of binaries run from the build folder (default_config_path,
# runtime/daemon_io.hpp): the source's config/ folder, named in a file beside the executables.
# It is written only here, into the build tree, and no install rule names it, so neither
# `cmake --install` nor the .deb carries a build path; an installed binary reads /etc/skid-nmpc.
# (A compile definition would end up in the installed binary itself.)
file(GENERATE OUTPUT "${PROJECT_BINARY_DIR}/bin/skid-build-config-dir"
     CONTENT "${PROJECT_SOURCE_DIR}/config\n")
