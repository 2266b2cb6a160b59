# The operator interface (programs/skid-nmpcd/operator, docs/operator.md): OperatorServer against a
# fake loop on
# a localhost port, skid-nmpcctl's exit codes, and the Python example client. Label operator.
if(TARGET skid_operator)
  skid_gtest(operator_server_test.cpp LINKS skid_operator LABELS operator)
  target_compile_definitions(operator_server_test PRIVATE
                             SKID_NMPCCTL="$<TARGET_FILE:skid-nmpcctl>")
  add_dependencies(operator_server_test skid-nmpcctl)
else()
  skid_test_group_opted_out(operator "no skid_operator target (SKID_BUILD_APPS=OFF)")
endif()

# The Python example client (docs/examples/operator_client.py, Debian's python3-grpcio and
# python3-protobuf) against the fake loop in a process of its own.
if(TARGET skid_operator)
  add_executable(operator_fake_daemon ${CMAKE_CURRENT_SOURCE_DIR}/operator_fake_daemon.cpp)
  target_link_libraries(operator_fake_daemon PRIVATE skid_operator skid_test_support)
  add_dependencies(operator_fake_daemon skid_operator_descriptor)
  add_test(NAME operator_python_client
           COMMAND ${SKID_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/python_client_test.py
                   $<TARGET_FILE:operator_fake_daemon>
                   ${PROJECT_SOURCE_DIR}/docs/examples/operator_client.py
                   ${SKID_OPERATOR_DESCRIPTOR} ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(operator_python_client PROPERTIES LABELS operator TIMEOUT 120)
endif()
