# The generated model code against a fresh run of codegen/generate.py. Label codegen.
include(${CMAKE_CURRENT_SOURCE_DIR}/codegen.cmake)
