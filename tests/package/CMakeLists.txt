# The Debian packages (debian/, tools/build-deb: dpkg-buildpackage in a copy of the sources, then
# lintian with no error and no warning allowed). Skipped (exit 77, reason printed) where
# dpkg-buildpackage, debhelper or lintian is missing. A full hardened build: label slow. It runs
# two compile jobs but takes one ctest slot: its single-threaded steps (dwz, the dbgsym archive,
# lintian) then leave no core idle (docs/daemon.md, "How the suite is scheduled").
add_test(NAME package_lintian
         COMMAND ${PROJECT_SOURCE_DIR}/tools/build-deb ${PROJECT_BINARY_DIR}/deb)
set_tests_properties(package_lintian PROPERTIES LABELS "package;slow" SKIP_RETURN_CODE 77
                     TIMEOUT 1800)
