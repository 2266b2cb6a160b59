# The operator interface (src/operator, docs/operator.md): OperatorServer against a fake loop on
# a localhost port, skid-nmpcctl's exit codes, and the Python example client. Label operator.
if(TARGET skid_operator)
  file(GLOB _operator_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/operator/*_test.cpp)
  foreach(_src ${_operator_tests})
    get_filename_component(_name ${_src} NAME_WE)
    add_executable(${_name} ${_src})
    target_include_directories(${_name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/operator)
    target_link_libraries(${_name} PRIVATE skid_operator skid_test_support GTest::gtest_main)
    target_compile_definitions(${_name} PRIVATE SKID_NMPCCTL="$<TARGET_FILE:skid-nmpcctl>")
    add_dependencies(${_name} skid-nmpcctl)
    gtest_discover_tests(${_name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS operator)
  endforeach()
endif()
