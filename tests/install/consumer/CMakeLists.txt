# A tiny consumer of the installed package, built by the ctest test install_find_package
# (tests/install/install.cmake) against a temporary install prefix.
cmake_minimum_required(VERSION 3.18)
project(skid_install_consumer LANGUAGES CXX)

# SKID_EXPECTED_VERSION (the test passes the project's) also exercises the version file.
find_package(skid_nmpc ${SKID_EXPECTED_VERSION} CONFIG REQUIRED)
# The test passes the prefix it installed into: the package must come from there, not from a
# system-wide install or the build tree.
if(DEFINED SKID_EXPECTED_PREFIX)
  file(REAL_PATH "${SKID_EXPECTED_PREFIX}" _expected)
  file(REAL_PATH "${skid_nmpc_DIR}" _found)
  string(FIND "${_found}" "${_expected}/" _at)
  if(NOT _at EQUAL 0)
    message(FATAL_ERROR "skid_nmpc found in ${_found}, expected under ${_expected}")
  endif()
endif()

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE skid::core)
