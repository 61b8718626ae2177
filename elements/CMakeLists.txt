# The GStreamer plugin "mimic": one element per file (a large one keeps its property table in
# NAME_settings.cpp), each a thin adapter over core/ and hw/.
# Every .cpp here except plugin.cpp goes into mimic_gst, which the plugin module and the GstHarness
# tests both link.
file(GLOB MIMIC_ELEMENT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM MIMIC_ELEMENT_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/plugin.cpp)
add_library(mimic_gst STATIC ${MIMIC_ELEMENT_SOURCES})
target_include_directories(mimic_gst PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(mimic_gst PUBLIC mimic_core mimic_hw PkgConfig::GST PRIVATE mimic_warnings)
target_compile_definitions(mimic_gst PUBLIC PACKAGE="mimic" VERSION="${PROJECT_VERSION}")

if(MIMIC_TSAN)
  # PUBLIC: the plugin module and the element tests that link these are instrumented too.
  target_compile_options(mimic_gst PUBLIC -fsanitize=thread -g -fno-omit-frame-pointer)
  target_link_options(mimic_gst PUBLIC -fsanitize=thread)
endif()

add_library(gstmimic MODULE ${CMAKE_CURRENT_SOURCE_DIR}/plugin.cpp)
target_link_libraries(gstmimic PRIVATE mimic_gst mimic_warnings)
set_target_properties(gstmimic PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${MIMIC_PLUGIN_DIR})
install(TARGETS gstmimic LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/gstreamer-1.0)
