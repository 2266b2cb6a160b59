# The config tests read the applications' sections too (src/apps/app_config.hpp).
target_link_libraries(config_test PRIVATE skid_app_config)
