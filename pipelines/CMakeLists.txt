# Declarative pipelines (YAML -> GstPipeline, checked before anything starts): a library that the
# `mimic run` / `mimic validate` commands and the tests both use.
file(GLOB MIMIC_PIPELINES_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/spec/*.cpp)
add_library(mimic_pipelines STATIC ${MIMIC_PIPELINES_SOURCES})
target_include_directories(mimic_pipelines PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(mimic_pipelines PUBLIC mimic_core PkgConfig::GST yaml-cpp PRIVATE mimic_warnings)

# The `mimic` command. Each subcommand lives in its own file under cli/ and registers itself.
file(GLOB MIMIC_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
add_executable(mimic ${MIMIC_CLI_SOURCES})
target_link_libraries(mimic PRIVATE mimic_pipelines mimic_gst mimic_core mimic_hw opencv_imgcodecs
                      mimic_warnings)
target_compile_definitions(mimic PRIVATE MIMIC_VERSION="${PROJECT_VERSION}"
                           MIMIC_BUILD_PLUGIN_DIR="${MIMIC_PLUGIN_DIR}")
install(TARGETS mimic RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/ DESTINATION ${CMAKE_INSTALL_DATADIR}/mimic/pipelines
        FILES_MATCHING PATTERN "*.yaml")
