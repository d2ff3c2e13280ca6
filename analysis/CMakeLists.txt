# analysis: composes io, pca and svm into separability, pairwise, grouping, prediction and basis.
file(GLOB WAM_ANALYSIS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(wam_analysis STATIC ${WAM_ANALYSIS_SOURCES})
target_include_directories(wam_analysis PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(wam_analysis PUBLIC wam_io wam_pca wam_svm Threads::Threads PRIVATE wam_warnings)
