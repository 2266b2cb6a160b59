# The operator interface (docs/operator.md): the gRPC service of proto/skid/operator/v1 and
# skid-nmpcctl. gRPC and protobuf stay in this folder: skid_daemon, which skid-sim and
# skid-replay link, never depends on them.
find_package(Threads REQUIRED)
find_package(Protobuf REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)
# Debian 12 ships gRPC's CMake package; pkg-config's grpc++ is the fallback where it is missing
# or does not load.
find_package(gRPC CONFIG QUIET)
if(TARGET gRPC::grpc++)
  set(SKID_GRPCXX gRPC::grpc++)
else()
  pkg_check_modules(GRPCXX REQUIRED IMPORTED_TARGET grpc++)
  set(SKID_GRPCXX PkgConfig::GRPCXX)
endif()
find_program(SKID_GRPC_CPP_PLUGIN grpc_cpp_plugin REQUIRED)
if(NOT Protobuf_PROTOC_EXECUTABLE)
  find_program(Protobuf_PROTOC_EXECUTABLE protoc REQUIRED)
endif()

# --- generated code: build tree only -------------------------------------------------------
set(SKID_PROTO_DIR "${PROJECT_SOURCE_DIR}/proto")
set(SKID_OPERATOR_PROTO "${SKID_PROTO_DIR}/skid/operator/v1/operator.proto")
set(_gen "${CMAKE_CURRENT_BINARY_DIR}/generated")
set(_stem "${_gen}/skid/operator/v1/operator")
# The descriptor set: the Python example client builds its messages from it (no generated
# Python, docs/operator.md, "Python").
set(SKID_OPERATOR_DESCRIPTOR "${_gen}/skid_operator_v1.desc" CACHE INTERNAL "")
add_custom_command(
  OUTPUT "${_stem}.pb.cc" "${_stem}.pb.h" "${_stem}.grpc.pb.cc" "${_stem}.grpc.pb.h"
         "${SKID_OPERATOR_DESCRIPTOR}"
  COMMAND "${CMAKE_COMMAND}" -E make_directory "${_gen}"
  COMMAND "${Protobuf_PROTOC_EXECUTABLE}" "-I${SKID_PROTO_DIR}" "--cpp_out=${_gen}"
          "--grpc_out=${_gen}" "--plugin=protoc-gen-grpc=${SKID_GRPC_CPP_PLUGIN}"
          "--descriptor_set_out=${SKID_OPERATOR_DESCRIPTOR}" --include_imports
          "${SKID_OPERATOR_PROTO}"
  COMMAND "${CMAKE_COMMAND}"
          "-DFILES=${_stem}.pb.cc;${_stem}.pb.h;${_stem}.grpc.pb.cc;${_stem}.grpc.pb.h"
          -P "${CMAKE_CURRENT_SOURCE_DIR}/fix_namespace.cmake"
  DEPENDS "${SKID_OPERATOR_PROTO}" "${CMAKE_CURRENT_SOURCE_DIR}/fix_namespace.cmake"
  COMMENT "protoc + grpc_cpp_plugin: skid/operator/v1/operator.proto" VERBATIM)
add_library(skid_operator_proto STATIC "${_stem}.pb.cc" "${_stem}.grpc.pb.cc")
target_include_directories(skid_operator_proto SYSTEM PUBLIC "${_gen}")
target_link_libraries(skid_operator_proto PUBLIC ${SKID_GRPCXX} protobuf::libprotobuf)
# Generated code: not ours to warn about.
target_compile_options(skid_operator_proto PRIVATE -w)
add_custom_target(skid_operator_descriptor DEPENDS "${SKID_OPERATOR_DESCRIPTOR}")

# --- the server (linked into skid-nmpcd by its owner) and its pieces ------------------------
add_library(skid_operator STATIC operator_server.cpp operator_status.cpp mission_source.cpp
            lease.cpp secret_file.cpp)
target_include_directories(skid_operator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(skid_operator PUBLIC skid_operator_proto skid_core skid_app_config
    skid_cli Threads::Threads PRIVATE PkgConfig::SODIUM)
# The daemon's headers (operator_link.hpp, mission.hpp, log.hpp) without linking skid_daemon:
# the real mission factory is the daemon's (make_mission, src/daemon_core/mission.cpp).
target_include_directories(skid_operator PUBLIC ${PROJECT_SOURCE_DIR}/src/daemon
                           ${PROJECT_SOURCE_DIR}/src/daemon_core)

# --- skid-nmpcctl -------------------------------------------------------------------------
add_executable(skid-nmpcctl ctl_main.cpp)
target_link_libraries(skid-nmpcctl PRIVATE skid_operator_proto skid_cli skid_version CLI11::CLI11
    nlohmann_json::nlohmann_json)

# The daemon's mission factory (make_mission of skid_daemon): a library of its own so that the
# server and its tests do not need skid_daemon. skid-nmpcd links it with skid_operator.
add_library(skid_operator_daemon STATIC daemon_mission_factory.cpp)
target_link_libraries(skid_operator_daemon PUBLIC skid_operator skid_daemon)
