# mimic: the two commands are `make demo` and `make test`. See README.md.
SHELL := /bin/bash
BUILD ?= build
BUILD_SAN ?= build-sanitize
BUILD_FUZZ ?= build-fuzz
# make fuzz: seconds per target (10 min each by default) and which targets (all by default).
FUZZ_SECONDS ?= 600
FUZZ_TARGETS ?=
BUILD_TSAN ?= build-tsan
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?=
WERROR ?= OFF

# Every Debian package the project needs to build, test, benchmark and run its demo.
PACKAGES := build-essential cmake pkg-config clang-format \
  libgstreamer1.0-dev libgstreamer-plugins-base1.0-dev gstreamer1.0-tools \
  gstreamer1.0-plugins-base gstreamer1.0-plugins-good gstreamer1.0-plugins-ugly gstreamer1.0-libav \
  libopencv-core-dev libopencv-imgproc-dev libopencv-imgcodecs-dev \
  libeigen3-dev libyaml-cpp-dev libusb-1.0-0-dev libcli11-dev nlohmann-json3-dev \
  umockdev libumockdev-dev libgtest-dev libgmock-dev libbenchmark-dev \
  python3-sklearn gnuplot-nox ccache \
  libcpp-httplib-dev chromium chromium-driver python3-selenium \
  libftdi1-dev \
  clang libclang-rt-14-dev locales

SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)

# ccache (Debian's) keeps its cache outside the clone (~/.cache/ccache unless CCACHE_DIR says
# otherwise); CCACHE_BASEDIR makes paths relative, so a fresh clone on the same machine, or a second
# work tree, reuses what an earlier build compiled. CMakeLists.txt uses ccache when it is installed.
export CCACHE_BASEDIR ?= $(CURDIR)
export CCACHE_MAXSIZE ?= 5G
# With -g (the sanitizer builds) ccache also hashes the working directory, so every clean clone
# missed the cache there and recompiled the whole ASan build. hash_dir off shares those objects
# across clones; DEBUG_PREFIX_MAP keeps their debug info right for any clone: it records paths
# relative to the checkout (./build-sanitize/core, not /tmp/clone-1/build-sanitize/core), and
# ccache does not hash that option. It changes no code, only the paths in the debug info.
export CCACHE_NOHASHDIR ?= 1
DEBUG_PREFIX_MAP := -fdebug-prefix-map=$(CURDIR)=.

.PHONY: all deps build test test-sanitize test-tsan fuzz demo bench format format-check clean install

all: build

# Installs only what is missing: quick when everything is there.
deps:
	@missing=$$(for p in $(PACKAGES); do \
	  [ "$$(dpkg-query -W -f='$${db:Status-Abbrev}' $$p 2>/dev/null)" = "ii " ] || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "make deps: installing $$(echo $$missing | wc -w) Debian packages: $$missing"; \
	  $(SUDO) apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -qq --no-install-recommends $$missing; \
	else echo "make deps: all $(words $(PACKAGES)) Debian packages present"; fi

$(BUILD)/CMakeCache.txt:
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release -DMIMIC_WERROR=$(WERROR) $(CMAKE_FLAGS)

build: deps $(BUILD)/CMakeCache.txt
	cmake --build $(BUILD) -j $(JOBS)

test: build
	ctest --test-dir $(BUILD) --output-on-failure -j $(JOBS) --timeout 600

# A second build with AddressSanitizer and UndefinedBehaviorSanitizer; any report fails the test.
# -O1 -g1: AddressSanitizer's own advice is -O1 for reasonable speed; -g1 (line tables) still gives
# file:line in every report, and compiles much faster than -O2 -g (core/classifier.cpp under
# ASan+UBSan: 8.3 s of CPU instead of 19.3 s; a test file 5.3 instead of 5.7), which is CI time.
SAN_FLAGS := -O1 -g1 -DNDEBUG $(DEBUG_PREFIX_MAP)
test-sanitize: deps
	cmake -S . -B $(BUILD_SAN) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DMIMIC_SANITIZE=ON \
	  -DCMAKE_C_FLAGS_RELWITHDEBINFO="$(SAN_FLAGS)" -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="$(SAN_FLAGS)" \
	  -DMIMIC_BUILD_BENCH=OFF -DMIMIC_WERROR=$(WERROR) $(CMAKE_FLAGS)
	cmake --build $(BUILD_SAN) -j $(JOBS)
	ASAN_OPTIONS=detect_leaks=0:abort_on_error=1:verify_asan_link_order=0 \
	UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
	  ctest --test-dir $(BUILD_SAN) --output-on-failure -j $(JOBS) --timeout 900

# ThreadSanitizer on the elements and their tests (core and hw as in the Release build, from the
# compiler cache). GLib's mutexes are annotated for TSan by tests/tsan/glib_tsan.c; the only
# suppressions (tests/tsan/suppressions.txt) are for system libraries. Any report fails the test.
# (The gst-launch-1.0 tests skip themselves: the system's gst-launch cannot load this plugin.)
# G_SLICE=always-malloc: GLib's slice allocator hands memory between threads under locks internal
# to GLib, which TSan cannot see; malloc it can.
TSAN_OPTIONS_ALL = suppressions=$(CURDIR)/tests/tsan/suppressions.txt:halt_on_error=1:second_deadlock_stack=1
test-tsan: deps
	cmake -S . -B $(BUILD_TSAN) -DCMAKE_BUILD_TYPE=Release -DMIMIC_TSAN=ON \
	  -DCMAKE_C_FLAGS="$(DEBUG_PREFIX_MAP)" -DCMAKE_CXX_FLAGS="$(DEBUG_PREFIX_MAP)" \
	  -DMIMIC_BUILD_BENCH=OFF -DMIMIC_WERROR=$(WERROR) $(CMAKE_FLAGS)
	cmake --build $(BUILD_TSAN) -j $(JOBS) --target test_elements gstmimic
	TSAN_OPTIONS=$(TSAN_OPTIONS_ALL) GST_REGISTRY_FORK=no G_SLICE=always-malloc \
	  ctest --test-dir $(BUILD_TSAN) -L elements --output-on-failure -j $(JOBS) --timeout 900

# libFuzzer (Debian's clang) on every parser of outside input, FUZZ_SECONDS each; findings in
# $(BUILD_FUZZ)/findings/, the figures in $(BUILD_FUZZ)/fuzz-report.json (tests/fuzz/README.md).
fuzz: deps
	CC=clang CXX=clang++ cmake -S . -B $(BUILD_FUZZ) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DMIMIC_FUZZ=ON \
	  -DMIMIC_BUILD_BENCH=OFF -DMIMIC_WERROR=OFF $(CMAKE_FLAGS)
	cmake --build $(BUILD_FUZZ) -j $(JOBS) --target fuzz_all
	@bash tests/fuzz/run.sh $(BUILD_FUZZ) $(FUZZ_SECONDS) $(FUZZ_TARGETS)

demo: build
	@bash tests/demo.sh $(BUILD)

bench: build
	@bash tests/bench/run.sh $(BUILD)

format:
	@git ls-files --cached --others --exclude-standard '*.cpp' '*.hpp' '*.h' '*.c' | xargs -r clang-format -i

format-check:
	@git ls-files --cached --others --exclude-standard '*.cpp' '*.hpp' '*.h' '*.c' | xargs -r clang-format --dry-run --Werror

install: build
	cmake --install $(BUILD)

clean:
	rm -rf $(BUILD) $(BUILD_SAN) $(BUILD_TSAN) $(BUILD_FUZZ)
