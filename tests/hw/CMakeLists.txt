# Hardware layer tests.
# test_hw_protocols: the pure encoders/decoders, byte for byte against the references' own bytes
# (no USB); the FTDI divisors also against libftdi 1.5 itself (its convert_baudrate_UT_export).
pkg_check_modules(LIBFTDI REQUIRED IMPORTED_TARGET libftdi1)
mimic_test(NAME test_hw_protocols SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_hw_protocols.cpp
           LIBS mimic_hw PkgConfig::LIBFTDI LABELS hw)

# test_hw_usb: the libusb transport and the controllers against devices emulated with umockdev.
# The preload library must be in place from process start (umockdev intercepts open/ioctl), so
# it goes into the test's environment; under ASan the preload precedes the ASan runtime, hence
# verify_asan_link_order=0 (the Makefile's test-sanitize sets it; it is repeated here).
pkg_check_modules(UMOCKDEV REQUIRED IMPORTED_TARGET umockdev-1.0)
find_library(UMOCKDEV_PRELOAD NAMES libumockdev-preload.so.0 umockdev-preload REQUIRED)
set(MIMIC_UMOCKDEV_ENV "LD_PRELOAD=${UMOCKDEV_PRELOAD}" "ASAN_OPTIONS=detect_leaks=0:abort_on_error=1:verify_asan_link_order=0")
# The emulator: the USB engine (usb_emulator) and the boards as their references describe them
# (emulated_boards); it uses nothing of hw/ but bytes.hpp, so it cannot agree with mimic by
# construction.
add_library(mimic_usb_emulator STATIC ${CMAKE_CURRENT_SOURCE_DIR}/usb_emulator.cpp
            ${CMAKE_CURRENT_SOURCE_DIR}/emulated_boards.cpp)
target_link_libraries(mimic_usb_emulator PUBLIC mimic_hw PkgConfig::UMOCKDEV PRIVATE mimic_warnings)
target_include_directories(mimic_usb_emulator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
mimic_test(NAME test_hw_usb SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_hw_usb.cpp
           LIBS mimic_usb_emulator mimic_hw PkgConfig::LIBFTDI ENV ${MIMIC_UMOCKDEV_ENV} LABELS hw)

# test_hw_servosink: the servosink element (registered statically, no plugin scan) on the
# emulated boards.
mimic_test(NAME test_hw_servosink SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_hw_servosink.cpp
           LIBS mimic_usb_emulator mimic_gst PkgConfig::GSTCHECK ENV ${MIMIC_UMOCKDEV_ENV}
           LABELS hw)
