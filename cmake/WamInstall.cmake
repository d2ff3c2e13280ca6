# cmake --install: the CLI, the static libraries, the public headers (include/wamsep/) and a CMake
# package, so that another project can
#   find_package(wam_separability 0.1 REQUIRED)
#   target_link_libraries(app PRIVATE wam_separability::wam_separability)
# tests/consumer builds such a project against an installed tree.
include(CMakePackageConfigHelpers)

# The one target a consumer links: the whole library.
add_library(wam_separability INTERFACE)
target_link_libraries(wam_separability INTERFACE wam_analysis)
target_compile_features(wam_separability INTERFACE cxx_std_20)  # the public headers are C++20

install(TARGETS wam-separability RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS wam_separability wam_api wam_io wam_pca wam_svm wam_analysis
        EXPORT wam_separability_targets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/wamsep DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES ${PROJECT_BINARY_DIR}/include/wamsep/version.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/wamsep)

set(WAM_PACKAGE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/wam_separability)
install(EXPORT wam_separability_targets NAMESPACE wam_separability:: DESTINATION ${WAM_PACKAGE_DIR}
        FILE wam_separabilityTargets.cmake)
configure_package_config_file(cmake/wam_separabilityConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/wam_separabilityConfig.cmake INSTALL_DESTINATION ${WAM_PACKAGE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/wam_separabilityConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/wam_separabilityConfig.cmake ${PROJECT_BINARY_DIR}/wam_separabilityConfigVersion.cmake
        DESTINATION ${WAM_PACKAGE_DIR})
