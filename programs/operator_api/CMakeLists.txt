# The operator interface's protocol (docs/operator.md): proto/skid/operator/v1 compiled by protoc
# and grpc_cpp_plugin into skid_operator_proto, shared by skid-nmpcd's server, skid-nmpcctl and
# skid-view. Only those link gRPC and protobuf: programs/runtime, which skid-sim and skid-replay
# link, never depends on them.
find_package(Protobuf REQUIRED)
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
