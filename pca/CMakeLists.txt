# pca: pure numerics on Eigen types (top-k directions, randomized SVD over a row-block source).
file(GLOB WAM_PCA_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(NOT WAM_PCA_SOURCES)  # while the layer is being written
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/empty.cpp "")
  set(WAM_PCA_SOURCES ${CMAKE_CURRENT_BINARY_DIR}/empty.cpp)
endif()
add_library(wam_pca STATIC ${WAM_PCA_SOURCES})
target_include_directories(wam_pca PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(wam_pca PUBLIC Eigen3::Eigen Spectra::Spectra PRIVATE wam_warnings)
