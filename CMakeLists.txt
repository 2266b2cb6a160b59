cmake_minimum_required(VERSION 3.18)
project(skid_nmpc VERSION 0.1.0 LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(SKID_BUILD_TESTS "Build the tests" ON)
option(SKID_BUILD_APPS "Build the daemon and tools (sockets, Ipopt apps)" ON)
# OFF: no Ipopt / MUMPS needed; the rti backend, the daemon and every non-Ipopt test still build,
# and make_solver with backend ipopt returns an error.
option(SKID_WITH_IPOPT "Build the Ipopt solver backend (needs coinor-libipopt-dev)" ON)
set(SKID_PYTHON "/usr/bin/python3" CACHE FILEPATH
    "Python with Debian's python3-sympy (codegen must match CI byte for byte)")

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(PkgConfig REQUIRED)
if(SKID_WITH_IPOPT)
  pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
else()
  message(STATUS "SKID_WITH_IPOPT=OFF: no Ipopt backend; Ipopt-only tests and tools are not built")
endif()
find_package(yaml-cpp REQUIRED)
# HMAC-SHA256 of the optional datagram authentication (docs/protocol.md, "Authentication").
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)

add_compile_options(-Wall -Wextra -Wpedantic)
# -DSKID_SANITIZE=ON (ASan + UBSan), -DSKID_FUZZ=ON (libFuzzer targets): cmake/sanitize.cmake
include(cmake/sanitize.cmake)

# --- generated model code (checked in; see codegen/) --------------------------------
add_library(skid_gen STATIC codegen/generated/skid_model_gen.c)
target_include_directories(skid_gen PUBLIC codegen/generated)
target_compile_options(skid_gen PRIVATE -Wno-unused-parameter -Wno-unused-variable)

# --- core library (src/): one small library per concept, so a test links only what it needs --
# skid_library(<name> <sources...> DEPS <targets...>): the static library skid_<name>. Its public
# headers are include/skid/ (installed as they are); src/ is private to the core, so a header of
# src/ is included by its path from there ("config/config_section.hpp").
function(skid_library name)
  cmake_parse_arguments(L "" "" "DEPS" ${ARGN})
  add_library(skid_${name} STATIC ${L_UNPARSED_ARGUMENTS})
  target_include_directories(skid_${name} PUBLIC
      $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>
      PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(skid_${name} PUBLIC Eigen3::Eigen ${L_DEPS})
endfunction()

skid_library(check src/check.cpp)
skid_library(metrics src/metrics.cpp)
skid_library(protocol src/protocol.cpp DEPS skid_check PkgConfig::SODIUM)
skid_library(model src/model.cpp DEPS skid_gen skid_check)
skid_library(text_file src/text_file.cpp)
skid_library(trajectory src/trajectory/trajectory.cpp src/trajectory/trajectory_file.cpp
             src/trajectory/feasibility.cpp src/trajectory/rescale.cpp src/trajectory/creep.cpp
             src/trajectory/ramp.cpp src/trajectory/reference.cpp src/trajectory/wheel_floor.cpp
             DEPS skid_model skid_text_file)
skid_library(plant src/plant/plant.cpp src/plant/plant_vslam_error.cpp DEPS skid_check skid_text_file)
skid_library(estimator src/estimator.cpp DEPS skid_model)
skid_library(ocp src/ocp.cpp DEPS skid_model)
# Solver backends (src/solver/): the factory, the rti backend (src/solver/rti/) and, with
# SKID_WITH_IPOPT, the Ipopt backend (src/solver/ipopt/). skid_rti stays as a name for the rti
# tests.
skid_library(solver src/solver/solver.cpp src/solver/rti/rti_solver.cpp DEPS skid_ocp)
if(SKID_WITH_IPOPT)
  target_sources(skid_solver PRIVATE src/solver/ipopt/ipopt_solver.cpp)
  target_link_libraries(skid_solver PUBLIC PkgConfig::IPOPT)
  target_compile_definitions(skid_solver PRIVATE SKID_WITH_IPOPT=1)
endif()
# Opt-in for executables only, never part of a library (an object library is not installed):
# Ipopt's CpuTime / SysTime read the monotonic clock instead of getrusage
# (src/solver/ipopt/wall_clock.cpp, docs/ipopt_profile.md). Linked into skid-nmpcd and the
# Ipopt-heavy test executables (tests/CMakeLists.txt).
if(SKID_WITH_IPOPT)
  add_library(skid_ipopt_wall_clock OBJECT src/solver/ipopt/wall_clock.cpp)
  target_link_libraries(skid_ipopt_wall_clock PRIVATE PkgConfig::IPOPT)
endif()
add_library(skid_rti INTERFACE)
target_link_libraries(skid_rti INTERFACE skid_solver)
skid_library(controller src/controller.cpp DEPS skid_ocp skid_solver skid_trajectory)
skid_library(config src/config/config.cpp
             DEPS skid_controller skid_plant skid_estimator skid_protocol yaml-cpp)

add_library(skid_core INTERFACE)
target_link_libraries(skid_core INTERFACE skid_check skid_text_file skid_metrics skid_protocol skid_model skid_trajectory
    skid_plant skid_estimator skid_ocp skid_solver skid_controller skid_config)
add_library(skid::core ALIAS skid_core)
add_subdirectory(src/app_config)  # the applications' config sections (also used by the config tests)
add_subdirectory(src/daemon_core)  # DaemonCore: the one control cycle of every program

# Regenerate codegen/generated from the symbolic model (Debian's python3-sympy).
add_custom_target(codegen
  COMMAND ${SKID_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/codegen/generate.py
          --out ${CMAKE_CURRENT_SOURCE_DIR}/codegen/generated
  COMMENT "Regenerating model code from codegen/generate.py")

# --version of every tool: project version and git revision (build tree header).
include(cmake/version.cmake)
if(SKID_BUILD_APPS)
  # programs/: one folder per program and programs/runtime, what they share; every executable
  # in build/bin.
  add_subdirectory(programs)
endif()

if(SKID_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# Install rules, exported package skid_nmpc (skid::core), man pages (debian/ packages them).
include(cmake/install.cmake OPTIONAL)
