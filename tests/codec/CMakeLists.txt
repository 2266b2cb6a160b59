# The integrators' reference codecs (tools/codec: C99 header, Python module) against the C++
# codec, and the worked examples of docs/protocol.md decoded byte for byte (tests/codec/).
add_library(skid_wire_c STATIC ${CMAKE_CURRENT_SOURCE_DIR}/c_side.c)
target_include_directories(skid_wire_c PRIVATE ${PROJECT_SOURCE_DIR}/tools/codec)
set_target_properties(skid_wire_c PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(skid_wire_c PRIVATE -Werror)
target_link_libraries(skid_wire_c PRIVATE m PkgConfig::SODIUM)  # the tag function of the test
add_executable(wire_codec_test ${CMAKE_CURRENT_SOURCE_DIR}/wire_codec_test.cpp)
target_link_libraries(wire_codec_test PRIVATE skid_protocol skid_wire_c GTest::gtest)
target_compile_definitions(wire_codec_test PRIVATE SKID_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(wire_codec_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "codec;protocol")
add_test(NAME wire_codec_python
         COMMAND ${SKID_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_python.py
                 $<TARGET_FILE:wire_codec_test>)
set_tests_properties(wire_codec_python PROPERTIES LABELS "codec;protocol")
