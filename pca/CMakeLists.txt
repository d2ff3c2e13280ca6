# pca: pure numerics on Eigen types (top-k directions, randomized SVD over a row-block source).
file(GLOB WAM_PCA_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(wam_pca STATIC ${WAM_PCA_SOURCES})
target_include_directories(wam_pca PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(wam_pca PUBLIC Eigen3::Eigen Spectra::Spectra PRIVATE wam_warnings)
