# Install rules: headers, both libraries, the CMake package (sabre::sabre, sabre::sabre_static)
# and a relocatable pkg-config file.
include(CMakePackageConfigHelpers)

set(SABRE_INSTALL_CMAKEDIR "${CMAKE_INSTALL_LIBDIR}/cmake/sabre" CACHE STRING
    "Where sabreConfig.cmake is installed, relative to the prefix")

install(DIRECTORY "${PROJECT_SOURCE_DIR}/include/sabre"
        DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}"
        COMPONENT sabre_development
        FILES_MATCHING PATTERN "*.h")

install(TARGETS sabre sabre_static
        EXPORT sabreTargets
        LIBRARY DESTINATION "${CMAKE_INSTALL_LIBDIR}" COMPONENT sabre_runtime
                NAMELINK_COMPONENT sabre_development
        ARCHIVE DESTINATION "${CMAKE_INSTALL_LIBDIR}" COMPONENT sabre_development
        RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}" COMPONENT sabre_runtime
        INCLUDES DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}")

install(EXPORT sabreTargets
        NAMESPACE sabre::
        DESTINATION "${SABRE_INSTALL_CMAKEDIR}"
        COMPONENT sabre_development)

configure_package_config_file(
  "${CMAKE_CURRENT_LIST_DIR}/sabreConfig.cmake.in"
  "${PROJECT_BINARY_DIR}/sabreConfig.cmake"
  INSTALL_DESTINATION "${SABRE_INSTALL_CMAKEDIR}")
# 0.x: a minor version bump may break the API, so only the same minor version is compatible.
write_basic_package_version_file(
  "${PROJECT_BINARY_DIR}/sabreConfigVersion.cmake"
  VERSION ${PROJECT_VERSION}
  COMPATIBILITY SameMinorVersion)
install(FILES "${PROJECT_BINARY_DIR}/sabreConfig.cmake" "${PROJECT_BINARY_DIR}/sabreConfigVersion.cmake"
        DESTINATION "${SABRE_INSTALL_CMAKEDIR}"
        COMPONENT sabre_development)

# pkg-config: prefix relative to the .pc file, so `cmake --install --prefix` anywhere works.
if(IS_ABSOLUTE "${CMAKE_INSTALL_LIBDIR}")
  set(SABRE_PC_PREFIX "${CMAKE_INSTALL_PREFIX}")
  set(SABRE_PC_LIBDIR "${CMAKE_INSTALL_LIBDIR}")
else()
  file(RELATIVE_PATH _rel "/root/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/root")
  string(REGEX REPLACE "/$" "" _rel "${_rel}")
  set(SABRE_PC_PREFIX "\${pcfiledir}/${_rel}")
  set(SABRE_PC_LIBDIR "\${prefix}/${CMAKE_INSTALL_LIBDIR}")
endif()
if(IS_ABSOLUTE "${CMAKE_INSTALL_INCLUDEDIR}")
  set(SABRE_PC_INCLUDEDIR "${CMAKE_INSTALL_INCLUDEDIR}")
else()
  set(SABRE_PC_INCLUDEDIR "\${prefix}/${CMAKE_INSTALL_INCLUDEDIR}")
endif()
configure_file("${CMAKE_CURRENT_LIST_DIR}/sabre.pc.in" "${PROJECT_BINARY_DIR}/sabre.pc" @ONLY)
install(FILES "${PROJECT_BINARY_DIR}/sabre.pc"
        DESTINATION "${CMAKE_INSTALL_LIBDIR}/pkgconfig"
        COMPONENT sabre_development)
