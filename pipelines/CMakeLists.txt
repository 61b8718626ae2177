# Declarative pipelines (YAML -> GstPipeline, checked before anything starts): a library that the
# `mimic run` / `mimic validate` commands and the tests both use.
file(GLOB MIMIC_PIPELINES_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/spec/*.cpp)
add_library(mimic_pipelines STATIC ${MIMIC_PIPELINES_SOURCES})
target_include_directories(mimic_pipelines PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(mimic_pipelines PUBLIC mimic_core PkgConfig::GST yaml-cpp PRIVATE mimic_warnings)

# The `mimic` command. Each subcommand lives in its own file under cli/ and registers itself.
file(GLOB MIMIC_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
add_executable(mimic ${MIMIC_CLI_SOURCES})
target_link_libraries(mimic PRIVATE mimic_pipelines mimic_gst mimic_core mimic_hw ${CMAKE_DL_LIBS}
                      mimic_warnings)
# OpenCV's image codecs in a module the command loads only when it reads or writes an image
# (pipelines/cli/image_codec.hpp): linked into the command, libopencv_imgcodecs made every start
# load about 140 shared libraries (GDAL, GDCM, HDF5, ...).
add_library(mimic_opencv_codecs MODULE ${CMAKE_CURRENT_SOURCE_DIR}/codecs/opencv_codecs.cpp)
target_link_libraries(mimic_opencv_codecs PRIVATE opencv_imgcodecs opencv_core mimic_warnings)
set_target_properties(mimic_opencv_codecs PROPERTIES LIBRARY_OUTPUT_DIRECTORY
                      ${CMAKE_BINARY_DIR}/lib/mimic)
install(TARGETS mimic_opencv_codecs LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/mimic)
add_dependencies(mimic mimic_opencv_codecs)
target_compile_definitions(mimic PRIVATE MIMIC_VERSION="${PROJECT_VERSION}"
                           MIMIC_BUILD_PLUGIN_DIR="${MIMIC_PLUGIN_DIR}"
                           MIMIC_BUILD_CODECS="$<TARGET_FILE:mimic_opencv_codecs>"
                           MIMIC_INSTALL_CODECS="${CMAKE_INSTALL_FULL_LIBDIR}/mimic/$<TARGET_FILE_NAME:mimic_opencv_codecs>"
                           MIMIC_SOURCE_PIPELINES_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
                           MIMIC_INSTALL_PIPELINES_DIR="${CMAKE_INSTALL_FULL_DATADIR}/mimic/pipelines")

# `mimic studio` (studio/): the page's server (cpp-httplib, Debian's libcpp-httplib-dev), the
# video through GStreamer (appsink), and the page's files compiled in (embed.cmake).
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
pkg_check_modules(GSTAPP REQUIRED IMPORTED_TARGET gstreamer-app-1.0)
file(GLOB MIMIC_STUDIO_ASSETS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/studio/assets/*)
file(GLOB MIMIC_STUDIO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/studio/*.cpp)
set(MIMIC_STUDIO_EMBEDDED ${CMAKE_CURRENT_BINARY_DIR}/studio_assets.cpp)
string(REPLACE ";" "|" MIMIC_STUDIO_ASSET_LIST "${MIMIC_STUDIO_ASSETS}")
add_custom_command(OUTPUT ${MIMIC_STUDIO_EMBEDDED}
                   COMMAND ${CMAKE_COMMAND} -DOUT=${MIMIC_STUDIO_EMBEDDED}
                           "-DFILES=${MIMIC_STUDIO_ASSET_LIST}"
                           -P ${CMAKE_CURRENT_SOURCE_DIR}/studio/embed.cmake
                   DEPENDS ${MIMIC_STUDIO_ASSETS} ${CMAKE_CURRENT_SOURCE_DIR}/studio/embed.cmake
                   COMMENT "Embedding the studio's page" VERBATIM)
target_sources(mimic PRIVATE ${MIMIC_STUDIO_SOURCES} ${MIMIC_STUDIO_EMBEDDED})
target_link_libraries(mimic PRIVATE PkgConfig::HTTPLIB PkgConfig::GSTAPP)
install(TARGETS mimic RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/ DESTINATION ${CMAKE_INSTALL_DATADIR}/mimic/pipelines
        FILES_MATCHING PATTERN "*.yaml")
