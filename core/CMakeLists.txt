# The method itself: no GStreamer, no USB. Every .cpp in this folder is part of it.
file(GLOB MIMIC_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(mimic_core STATIC ${MIMIC_CORE_SOURCES})
target_include_directories(mimic_core PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(mimic_core PUBLIC mimic_base Eigen3::Eigen opencv_core opencv_imgproc yaml-cpp
                      PRIVATE mimic_warnings)
# The warping kernels' costs are bit for bit the brute force's, in every vector width: no
# multiply-add fused (the AVX-512 build of the search could, GCC contracts by default).
set_source_files_properties(warp_search.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
