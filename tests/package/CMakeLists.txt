# The Debian packages (debian/, tools/build-deb: dpkg-buildpackage in a copy of the sources, then
# lintian with no error and no warning allowed). Skipped (exit 77, reason printed) where
# dpkg-buildpackage, debhelper or lintian is missing. A full hardened build: label slow.
add_test(NAME package_lintian
         COMMAND ${PROJECT_SOURCE_DIR}/tools/build-deb ${PROJECT_BINARY_DIR}/deb)
set_tests_properties(package_lintian PROPERTIES LABELS "package;slow" SKIP_RETURN_CODE 77
                     TIMEOUT 1800 RUN_SERIAL TRUE)
