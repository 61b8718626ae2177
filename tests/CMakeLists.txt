find_package(GTest REQUIRED)
include(GoogleTest)
pkg_check_modules(GSTCHECK REQUIRED IMPORTED_TARGET gstreamer-check-1.0)

set(MIMIC_TEST_DATA_DIR "${MIMIC_SHARED_DIR}/data")

# A German locale (decimal comma) for the tests that check mimic's text formats ignore the
# process's locale (tests/base/comma_locale.hpp): gst-launch-1.0 and desktop programs call
# setlocale(LC_ALL, ""), and mimic's elements write and read files inside them. Made once per build
# with localedef from Debian's `locales` package (in the Makefile's PACKAGES); without it those
# tests skip, saying so. The tests find it through MIMIC_TEST_LOCPATH.
find_program(MIMIC_LOCALEDEF localedef)
set(MIMIC_TEST_LOCALE_ENV "")
if(MIMIC_LOCALEDEF AND EXISTS /usr/share/i18n/locales/de_DE)
  set(MIMIC_TEST_LOCALE_DIR ${CMAKE_BINARY_DIR}/test-locale)
  set(_locale ${MIMIC_TEST_LOCALE_DIR}/de_DE.UTF-8)
  # localedef exits 1 on warnings about the locale's sources even when it wrote the locale.
  add_custom_command(
    OUTPUT ${_locale}/LC_NUMERIC
    COMMAND ${CMAKE_COMMAND} -E make_directory ${MIMIC_TEST_LOCALE_DIR}
    COMMAND sh -c "'${MIMIC_LOCALEDEF}' -c -i de_DE -f UTF-8 '${_locale}' || test -f '${_locale}/LC_NUMERIC'"
    COMMENT "Making the de_DE.UTF-8 locale for the tests"
    VERBATIM)
  add_custom_target(test_locale ALL DEPENDS ${_locale}/LC_NUMERIC)
  set(MIMIC_TEST_LOCALE_ENV "MIMIC_TEST_LOCPATH=${MIMIC_TEST_LOCALE_DIR}")
endif()

# mimic_test(NAME name SOURCES ... LIBS ... [ENV k=v ...] [WRAPPER cmd...])
# One GoogleTest executable; each TEST becomes a CTest test.
function(mimic_test)
  cmake_parse_arguments(T "" "NAME" "SOURCES;LIBS;ENV;WRAPPER;LABELS" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} GTest::gtest GTest::gmock GTest::gtest_main mimic_warnings)
  target_compile_definitions(${T_NAME} PRIVATE
    MIMIC_SHARED_DIR="${MIMIC_SHARED_DIR}"
    MIMIC_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    MIMIC_BINARY_DIR="${CMAKE_BINARY_DIR}"
    MIMIC_PLUGIN_DIR="${MIMIC_PLUGIN_DIR}"
    MIMIC_CLI="$<TARGET_FILE:mimic>")
  # The environment and the WRAPPER command go in front of the test command through `env`:
  # gtest_discover_tests flattens a list-valued ENVIRONMENT property, so only its first variable
  # would reach the test.
  set_target_properties(${T_NAME} PROPERTIES CROSSCOMPILING_EMULATOR
                        "env;MIMIC_TEST_TMP=${CMAKE_BINARY_DIR}/test-tmp;${MIMIC_TEST_LOCALE_ENV};${T_ENV};${T_WRAPPER}")
  gtest_discover_tests(${T_NAME} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60
                       PROPERTIES LABELS "${T_LABELS}"
                       TEST_PREFIX "${T_NAME}.")
endfunction()

# Core: every tests/core/*.cpp in one executable, no GStreamer, no USB.
file(GLOB CORE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/core/*.cpp)
mimic_test(NAME test_core SOURCES ${CORE_TEST_SOURCES} LIBS mimic_core LABELS core)

# Elements: GstHarness tests against the built plugin.
file(GLOB ELEMENT_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/elements/*.cpp)
if(ELEMENT_TEST_SOURCES)
  mimic_test(NAME test_elements SOURCES ${ELEMENT_TEST_SOURCES} LIBS mimic_gst PkgConfig::GSTCHECK
             ENV "GST_PLUGIN_PATH=${MIMIC_PLUGIN_DIR}" "GST_REGISTRY=${CMAKE_BINARY_DIR}/test-registry.bin"
             LABELS elements)
  add_dependencies(test_elements gstmimic)
  if(MIMIC_TSAN)
    # GLib's futex-based GMutex and GCond, annotated for ThreadSanitizer (tsan/glib_tsan.c): the
    # program's definitions are exported, so that GStreamer and the plugins bind to them.
    target_sources(test_elements PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tsan/glib_tsan.c)
    target_link_libraries(test_elements PRIVATE ${CMAKE_DL_LIBS})
    foreach(f g_mutex_lock g_mutex_unlock g_mutex_trylock g_cond_wait g_cond_wait_until
              g_async_queue_push g_async_queue_push_front g_async_queue_pop
              g_async_queue_try_pop g_async_queue_timeout_pop gst_mini_object_unref
              g_bytes_unref g_rec_mutex_lock g_rec_mutex_unlock g_rec_mutex_trylock
              g_rw_lock_writer_lock g_rw_lock_writer_unlock g_rw_lock_writer_trylock
              g_rw_lock_reader_lock g_rw_lock_reader_unlock g_rw_lock_reader_trylock)
      target_link_options(test_elements PRIVATE "LINKER:--export-dynamic-symbol=${f}")
    endforeach()
  endif()
endif()

# The command line: runs build/bin/mimic as a user would.
file(GLOB CLI_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
if(CLI_TEST_SOURCES)
  mimic_test(NAME test_cli SOURCES ${CLI_TEST_SOURCES} LIBS mimic_core
             ENV "GST_PLUGIN_PATH=${MIMIC_PLUGIN_DIR}" "GST_REGISTRY=${CMAKE_BINARY_DIR}/test-registry.bin"
             LABELS cli)
  add_dependencies(test_cli mimic gstmimic)
endif()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/hw/CMakeLists.txt)
  add_subdirectory(hw)
endif()

# Declarative pipelines: the YAML -> GstPipeline library (pipelines/spec/), without the command.
file(GLOB PIPELINES_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/pipelines/*.cpp)
if(PIPELINES_TEST_SOURCES)
  mimic_test(NAME test_pipelines SOURCES ${PIPELINES_TEST_SOURCES} LIBS mimic_pipelines
             LABELS pipelines)
endif()

# mimic studio (pipelines/studio/): its server through Python's urllib, and the page in Debian's
# Chromium driven by Selenium through chromedriver. Debian's python3 (/usr/bin), where
# python3-selenium lives; exit 77 (no chromium, chromedriver or selenium) is reported as skipped.
find_program(MIMIC_DEBIAN_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(MIMIC_DEBIAN_PYTHON)
  foreach(t "server Server" "server BadInput" "server CameraTakes" "browser StudioInBrowser")
    string(REPLACE " " ";" parts "${t}")
    list(GET parts 0 file)
    list(GET parts 1 case)
    add_test(NAME studio.${case}
             COMMAND ${MIMIC_DEBIAN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/studio/test_studio_${file}.py
                     -v ${case})
    set_tests_properties(studio.${case} PROPERTIES
      ENVIRONMENT "MIMIC_CLI=$<TARGET_FILE:mimic>;MIMIC_PLUGIN_DIR=${MIMIC_PLUGIN_DIR};MIMIC_TEST_TMP=${CMAKE_BINARY_DIR}/test-tmp;GST_PLUGIN_PATH=${MIMIC_PLUGIN_DIR};GST_REGISTRY=${CMAKE_BINARY_DIR}/test-registry.bin;PYTHONDONTWRITEBYTECODE=1"
      SKIP_RETURN_CODE 77 LABELS studio TIMEOUT 300)
    if(case STREQUAL "StudioInBrowser")
      # Chromium, the studio and its pipeline runs keep both cores busy: run it alone.
      set_tests_properties(studio.${case} PROPERTIES PROCESSORS 2)
    endif()
  endforeach()
else()
  message(STATUS "No /usr/bin/python3: the studio tests are not registered (make deps installs it)")
endif()

# Layering: base/ uses only the standard library, hw/ only base/ and libusb (include
# graphs from the compiler, link libraries from CMake). tests/layering.cmake.
get_target_property(MIMIC_BASE_LINKS mimic_base LINK_LIBRARIES)
get_target_property(MIMIC_HW_LINKS mimic_hw LINK_LIBRARIES)
string(REPLACE ";" "\\;" MIMIC_BASE_LINKS_ARG "${MIMIC_BASE_LINKS}")
string(REPLACE ";" "\\;" MIMIC_HW_LINKS_ARG "${MIMIC_HW_LINKS}")
string(REPLACE ";" "\\;" MIMIC_USB_INCLUDE_ARG "${LIBUSB_INCLUDE_DIRS}")
add_test(NAME layering
         COMMAND ${CMAKE_COMMAND} -DCXX=${CMAKE_CXX_COMPILER} -DSRC=${CMAKE_SOURCE_DIR}
                 -DUSB_INCLUDE=${MIMIC_USB_INCLUDE_ARG} -DBASE_LINKS=${MIMIC_BASE_LINKS_ARG}
                 -DHW_LINKS=${MIMIC_HW_LINKS_ARG} -P ${CMAKE_CURRENT_SOURCE_DIR}/layering.cmake)
set_tests_properties(layering PROPERTIES LABELS base)

# The base library on its own: tests/base/*.cpp link mimic_base only.
file(GLOB BASE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/base/*.cpp)
mimic_test(NAME test_base SOURCES ${BASE_TEST_SOURCES} LIBS mimic_base LABELS base)

# Fuzz targets: replayed over the kept corpus here; run with libFuzzer by `make fuzz`.
add_subdirectory(fuzz)
