include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

if(DEFINED SKBUILD)
  # Wheel layout: site-packages/dualasm/{lib,include,share}; the extension sits beside lib/.
  set(DUALASM_LIBDIR lib)
else()
  set(DUALASM_LIBDIR ${CMAKE_INSTALL_LIBDIR})
endif()
set(DUALASM_CMAKEDIR ${DUALASM_LIBDIR}/cmake/dualasm)

install(TARGETS dualasm_core dualasm_render EXPORT dualasmTargets
  LIBRARY DESTINATION ${DUALASM_LIBDIR}
  ARCHIVE DESTINATION ${DUALASM_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY cpp/include/dualasm DESTINATION include)
install(DIRECTORY urdf meshes DESTINATION share/dualasm OPTIONAL)
install(EXPORT dualasmTargets NAMESPACE dualasm:: DESTINATION ${DUALASM_CMAKEDIR})

set(DUALASM_DATA_DIR share/dualasm)
configure_package_config_file(cmake/dualasmConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/dualasmConfig.cmake
  INSTALL_DESTINATION ${DUALASM_CMAKEDIR}
  PATH_VARS DUALASM_DATA_DIR)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/dualasmConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/dualasmConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/dualasmConfigVersion.cmake DESTINATION ${DUALASM_CMAKEDIR})
