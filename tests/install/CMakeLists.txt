# The installed tree: find_package from a consumer, and every tool's default paths. Label install.
include(${CMAKE_CURRENT_SOURCE_DIR}/install.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/install_paths.cmake)
