# The installed tree: find_package from a consumer, every tool's default paths, the documents'
# links. Label install.
include(${CMAKE_CURRENT_SOURCE_DIR}/install.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/install_paths.cmake)
# Every relative link of README.md, docs/ and codegen/README.md resolves in the source tree.
add_test(NAME doc_links
         COMMAND ${SKID_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/doc_links.py ${PROJECT_SOURCE_DIR}
                 README.md docs codegen/README.md)
set_tests_properties(doc_links PROPERTIES LABELS install TIMEOUT 60)
