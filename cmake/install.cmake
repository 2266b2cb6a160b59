# Install rules and the exported CMake package `skid_nmpc` (targets skid::core, skid::model, ...);
# the Debian packages are built from them by debian/ (tools/build-deb). Included at the end of
# the top-level CMakeLists.txt, after every target exists.
#
# Components: Development (static libraries, headers, CMake package) and Runtime (executables,
# config, systemd unit, docs). `cmake --install <build> --component Development` needs only the
# libraries built.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(SKID_INSTALL_CMAKEDIR "${CMAKE_INSTALL_LIBDIR}/cmake/skid_nmpc")
set(SKID_INSTALL_DATADIR "${CMAKE_INSTALL_DATADIR}/skid-nmpc")
set(SKID_INSTALL_DOCDIR "${CMAKE_INSTALL_DATADIR}/doc/skid-nmpc")

# --- libraries and headers ------------------------------------------------------------------
# Every static skid_* library of the top-level directory (the modules and skid_gen), so a new
# module is exported without editing this file. The libraries of src/app_config, src/daemon_core
# and programs/ stay private.
get_property(_skid_dir_targets DIRECTORY "${PROJECT_SOURCE_DIR}" PROPERTY BUILDSYSTEM_TARGETS)
set(SKID_EXPORTED_LIBS "")
foreach(_t IN LISTS _skid_dir_targets)
  get_target_property(_type ${_t} TYPE)
  if(_t MATCHES "^skid_" AND _type STREQUAL "STATIC_LIBRARY")
    list(APPEND SKID_EXPORTED_LIBS ${_t})
  endif()
endforeach()

# Exported as skid::<name without skid_>: skid::model, skid::gen, ... and skid::core.
foreach(_t IN LISTS SKID_EXPORTED_LIBS ITEMS skid_core)
  string(REGEX REPLACE "^skid_" "" _name ${_t})
  set_target_properties(${_t} PROPERTIES EXPORT_NAME ${_name})
endforeach()

# skid_gen's include directory is a plain source path, which an installed package must not
# carry; point the installed target at the installed copy of the generated header instead.
set_property(TARGET skid_gen PROPERTY INTERFACE_INCLUDE_DIRECTORIES
    "$<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/codegen/generated>"
    "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/skid/generated>")

install(TARGETS ${SKID_EXPORTED_LIBS} skid_core
        EXPORT skid_nmpcTargets
        ARCHIVE DESTINATION "${CMAKE_INSTALL_LIBDIR}" COMPONENT Development)
install(DIRECTORY "${PROJECT_SOURCE_DIR}/include/skid" DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}"
        COMPONENT Development FILES_MATCHING PATTERN "*.hpp")
# The operator interface's protocol, for clients in any language (docs/operator.md).
install(FILES "${PROJECT_SOURCE_DIR}/proto/skid/operator/v1/operator.proto"
        DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}/skid/operator/v1" COMPONENT Development)
install(DIRECTORY "${PROJECT_SOURCE_DIR}/codegen/generated/"
        DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}/skid/generated"
        COMPONENT Development FILES_MATCHING PATTERN "*.h")

install(EXPORT skid_nmpcTargets NAMESPACE skid:: FILE skid_nmpcTargets.cmake
        DESTINATION "${SKID_INSTALL_CMAKEDIR}" COMPONENT Development)
configure_package_config_file("${CMAKE_CURRENT_LIST_DIR}/skid_nmpcConfig.cmake.in"
    "${PROJECT_BINARY_DIR}/skid_nmpcConfig.cmake" INSTALL_DESTINATION "${SKID_INSTALL_CMAKEDIR}")
# 0.x: a minor version may break the API.
write_basic_package_version_file("${PROJECT_BINARY_DIR}/skid_nmpcConfigVersion.cmake"
    VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES "${PROJECT_BINARY_DIR}/skid_nmpcConfig.cmake"
              "${PROJECT_BINARY_DIR}/skid_nmpcConfigVersion.cmake"
        DESTINATION "${SKID_INSTALL_CMAKEDIR}" COMPONENT Development)

include("${CMAKE_CURRENT_LIST_DIR}/manpages.cmake")

# --- executables ----------------------------------------------------------------------------
# Only the ones this configuration defines (some are optional or still being written); a target
# left out of `all` is not installed, since `cmake --install` would fail on its missing file.
foreach(_exe skid-eval skid-nmpcd skid-sim skid-replay skid-bench skid-nmpcctl skid-view)
  if(TARGET ${_exe})
    get_target_property(_excluded ${_exe} EXCLUDE_FROM_ALL)
    if(NOT _excluded)
      install(TARGETS ${_exe} RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}" COMPONENT Runtime)
    endif()
  endif()
endforeach()
# skid-identify and skid-record (Python): configured with the version and where their codec is
# installed.
set(SKID_CODEC_DIR "${CMAKE_INSTALL_FULL_DATADIR}/skid-nmpc/codec")
foreach(_py skid-identify skid-record)
  configure_file("${PROJECT_SOURCE_DIR}/tools/${_py}" "${PROJECT_BINARY_DIR}/bin/${_py}" @ONLY)
  install(PROGRAMS "${PROJECT_BINARY_DIR}/bin/${_py}" DESTINATION "${CMAKE_INSTALL_BINDIR}"
          COMPONENT Runtime)
endforeach()
install(FILES "${PROJECT_SOURCE_DIR}/tools/codec/skid_wire.py"
              "${PROJECT_SOURCE_DIR}/tools/codec/skid_capture.py" DESTINATION "${SKID_INSTALL_DATADIR}/codec"
        COMPONENT Runtime)
if(SKID_HELP2MAN AND SKID_GZIP)  # their man pages, like the compiled tools' (cmake/manpages.cmake)
  foreach(_py identify record)
    if(_py STREQUAL identify)
      set(_what "fit the platform's model parameters to a capture of its UDP traffic")
    else()
      set(_what "teach a path by driving it: a timed trajectory from the pose stream")
    endif()
    set(_page "${PROJECT_BINARY_DIR}/man/skid-${_py}.1")
    add_custom_command(OUTPUT "${_page}.gz"
      COMMAND "${CMAKE_COMMAND}" -E make_directory "${PROJECT_BINARY_DIR}/man"
      COMMAND "${SKID_HELP2MAN}" --no-info --no-discard-stderr --section=1 "--name=${_what}"
              "--output=${_page}" "${PROJECT_BINARY_DIR}/bin/skid-${_py}"
      COMMAND "${SKID_GZIP}" -9nf "${_page}"
      DEPENDS "${PROJECT_SOURCE_DIR}/tools/skid-${_py}" COMMENT "help2man skid-${_py}.1" VERBATIM)
    add_custom_target(man_${_py} ALL DEPENDS "${_page}.gz")
    install(FILES "${_page}.gz" DESTINATION "${CMAKE_INSTALL_MANDIR}/man1" COMPONENT Runtime)
  endforeach()
endif()
install(PROGRAMS "${PROJECT_SOURCE_DIR}/tools/plot_results.py"
        DESTINATION "${SKID_INSTALL_DATADIR}/tools" COMPONENT Runtime OPTIONAL)

# --- configuration, systemd unit, docs ------------------------------------------------------
# The defaults and example trajectories as reference copies (share/skid-nmpc/config) ...
install(DIRECTORY "${PROJECT_SOURCE_DIR}/config/" DESTINATION "${SKID_INSTALL_DATADIR}/config"
        COMPONENT Runtime FILES_MATCHING PATTERN "*.yaml" PATTERN "*.csv" PATTERN "*.tum"
        PATTERN "*.md")
# ... and where skid-nmpcd / skid-sim look for their defaults (programs/runtime/daemon_io.cpp:
# /etc/skid-nmpc): <prefix>/etc/skid-nmpc, i.e. /etc/skid-nmpc for the /usr prefix (the GNU rule;
# decided at install time because cpack and `cmake --install --prefix` pick the prefix then).
file(GLOB SKID_DEFAULT_CONFIGS CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/config/*.yaml")
if(SKID_DEFAULT_CONFIGS)
  list(JOIN SKID_DEFAULT_CONFIGS "\" \"" _skid_quoted)
  install(CODE "
    if(CMAKE_INSTALL_PREFIX STREQUAL \"/usr\")
      set(_skid_etc \"/etc/skid-nmpc\")
    else()
      set(_skid_etc \"\${CMAKE_INSTALL_PREFIX}/etc/skid-nmpc\")
    endif()
    # (file(INSTALL) prepends DESTDIR itself, as DESTDIR staging (dh_auto_install) relies on.)
    file(INSTALL DESTINATION \"\${_skid_etc}\" TYPE FILE FILES \"${_skid_quoted}\")
    " COMPONENT Runtime)
endif()
# The systemd units (skid-nmpcd, and skid-view beside it; each once config/ has it), with their
# /usr/local/ paths (a hand install) moved to the install prefix: /usr/bin/skid-nmpcd in the .deb.
install(CODE "
  foreach(_name skid-nmpcd skid-view)
    set(_unit \"${PROJECT_SOURCE_DIR}/config/\${_name}.service\")
    if(EXISTS \"\${_unit}\")
      file(READ \"\${_unit}\" _text)
      string(REPLACE \"/usr/local/\" \"\${CMAKE_INSTALL_PREFIX}/\" _text \"\${_text}\")
      file(WRITE \"${PROJECT_BINARY_DIR}/generated/unit/\${_name}.service\" \"\${_text}\")
      # /lib/systemd/system for the /usr prefix (where Debian 12's systemd and debhelper look).
      if(CMAKE_INSTALL_PREFIX STREQUAL \"/usr\")
        set(_unit_dir \"/lib/systemd/system\")
      else()
        set(_unit_dir \"\${CMAKE_INSTALL_PREFIX}/lib/systemd/system\")
      endif()
      file(INSTALL DESTINATION \"\${_unit_dir}\" TYPE FILE
           FILES \"${PROJECT_BINARY_DIR}/generated/unit/\${_name}.service\")
    endif()
  endforeach()
  " COMPONENT Runtime)
# The documentation keeps the source tree's layout (README.md beside docs/ and codegen/README.md),
# so every link between the pages works where it is installed too (tests/install: doc_links).
install(FILES "${PROJECT_SOURCE_DIR}/README.md" DESTINATION "${SKID_INSTALL_DOCDIR}"
        COMPONENT Runtime)
install(DIRECTORY "${PROJECT_SOURCE_DIR}/docs/" DESTINATION "${SKID_INSTALL_DOCDIR}/docs"
        COMPONENT Runtime)
install(FILES "${PROJECT_SOURCE_DIR}/codegen/README.md" DESTINATION "${SKID_INSTALL_DOCDIR}/codegen"
        COMPONENT Runtime)

# --- Debian packages ------------------------------------------------------------------------
# debian/ (dpkg-buildpackage, debhelper) packages what these rules install: skid-nmpc (Runtime),
# skid-nmpc-dev (Development) and skid-nmpc-dbgsym; tools/build-deb builds and lintian-checks them.
