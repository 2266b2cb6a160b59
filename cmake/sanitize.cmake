# Instrumented builds, each in its own build directory (tools/run-tests makes them):
#   -DSKID_SANITIZE=ON  AddressSanitizer + UndefinedBehaviorSanitizer on every target; any
#                       undefined behaviour aborts (-fno-sanitize-recover=undefined)
#   -DSKID_FUZZ=ON      clang only: libFuzzer coverage instrumentation (-fsanitize=fuzzer-no-link)
#                       everywhere and the fuzz_* targets of tests/fuzz (implies SKID_SANITIZE)
# The normal build uses neither.
option(SKID_SANITIZE "Build everything with ASan + UBSan" OFF)
option(SKID_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; implies SKID_SANITIZE)" OFF)
if(SKID_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "SKID_FUZZ needs clang (-DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++)")
  endif()
  set(SKID_SANITIZE ON)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
# -g1, line tables only (the last -g option wins over the build type's -g; clang and gcc): a
# report's stack still names file and line, and the build is faster and its objects far smaller
# than with full debug information (measured: docs/results.md, "CI").
if(SKID_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer -g1)
  add_link_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined)
endif()
