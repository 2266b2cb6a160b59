# skid-nmpcctl: the operator's command-line client (docs/operator.md).
add_executable(skid-nmpcctl main.cpp)
target_link_libraries(skid-nmpcctl PRIVATE skid_operator_proto skid_cli skid_version CLI11::CLI11
    nlohmann_json::nlohmann_json)
