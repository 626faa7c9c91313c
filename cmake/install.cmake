# The installed CMake package: the libraries, their public headers and the exported targets
# chainshift::core, chainshift::io, (with the Vulkan backend) chainshift::gpu and (with the preview
# renderer) chainshift::render, found with
#   find_package(chainshift 0.1 CONFIG REQUIRED)                         # core and io
#   find_package(chainshift 0.1 CONFIG REQUIRED COMPONENTS gpu)          # and the Vulkan backend
#   find_package(chainshift 0.1 CONFIG REQUIRED COMPONENTS gpu render)   # and the preview renderer
# The shaders need nothing at run time: their SPIR-V is compiled into chainshift_gpu (cmake/gpu.cmake).
include(CMakePackageConfigHelpers)

set(CHAINSHIFT_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/chainshift)

set(chainshift_install_destinations ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
                                      RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS chainshift_core chainshift_io EXPORT chainshift-targets ${chainshift_install_destinations})
install(EXPORT chainshift-targets NAMESPACE chainshift:: DESTINATION ${CHAINSHIFT_INSTALL_CMAKEDIR})

# The GPU backend is its own export set, so a package built without Vulkan still loads, and a host
# without Vulkan can use core and io from a package built with it.
set(CHAINSHIFT_PACKAGE_GPU OFF)
# The preview renderer (chainshift::render, component render) likewise, on top of gpu: its shaders
# are compiled into the library too, and stb (libstb-dev) is its only other dependency, linked
# privately (a static chainshift_render passes the library's path on to the host's link).
set(CHAINSHIFT_PACKAGE_RENDER OFF)
set(chainshift_headers_left_out PATTERN gpu.h EXCLUDE PATTERN render.h EXCLUDE)
if(TARGET chainshift_gpu)
  set(CHAINSHIFT_PACKAGE_GPU ON)
  set(chainshift_headers_left_out PATTERN render.h EXCLUDE)
  install(TARGETS chainshift_gpu EXPORT chainshift-gpu-targets ${chainshift_install_destinations})
  install(EXPORT chainshift-gpu-targets NAMESPACE chainshift:: DESTINATION ${CHAINSHIFT_INSTALL_CMAKEDIR})
endif()
if(TARGET chainshift_render)
  set(CHAINSHIFT_PACKAGE_RENDER ON)
  set(chainshift_headers_left_out)
  install(TARGETS chainshift_render EXPORT chainshift-render-targets ${chainshift_install_destinations})
  install(EXPORT chainshift-render-targets NAMESPACE chainshift:: DESTINATION ${CHAINSHIFT_INSTALL_CMAKEDIR})
endif()
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/chainshift DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        FILES_MATCHING PATTERN "*.h" ${chainshift_headers_left_out})

if(TARGET chainshift)
  install(TARGETS chainshift RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
install(FILES ${PROJECT_SOURCE_DIR}/LICENSE DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/chainshift)

configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/chainshift-config.cmake.in
                              ${PROJECT_BINARY_DIR}/chainshift-config.cmake
                              INSTALL_DESTINATION ${CHAINSHIFT_INSTALL_CMAKEDIR})
# 0.x: a minor version may change the API, so 0.1 accepts 0.1.* only.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/chainshift-config-version.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/chainshift-config.cmake ${PROJECT_BINARY_DIR}/chainshift-config-version.cmake
        DESTINATION ${CHAINSHIFT_INSTALL_CMAKEDIR})
