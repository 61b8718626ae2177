# The base library: errors, CRC-32, atomic writes and locks, the bounded file reader and the checked
# state-file container. Standard library only (checked by the `layering` test), so that hw/ can
# link it without the method's dependencies (Eigen, OpenCV, yaml-cpp). docs/architecture.md says
# why it lives here.
file(GLOB MIMIC_BASE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(mimic_base STATIC ${MIMIC_BASE_SOURCES})
target_include_directories(mimic_base PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(mimic_base PRIVATE mimic_warnings)
