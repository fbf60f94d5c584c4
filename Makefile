# uavkf — the two commands a user needs are `make demo` and `make test`.
JOBS  ?= $(shell nproc 2>/dev/null || echo 2)
BUILD ?= build
ASAN  ?= build-asan
CMAKE_FLAGS ?=

.PHONY: all deps configure build demo test test-configure test-release fuzz hostile soak bench install clean

all: build

deps:
	@bash scripts/deps.sh

# Ninja (scripts/deps.sh installs it) compiles a target's sources while the libraries it
# links are still being built; a build folder made earlier keeps its generator.
generator = $(if $(wildcard $(1)/CMakeCache.txt),,-G Ninja)
PYTHON ?= /usr/bin/python3
PREFIX ?= /usr/local

configure: deps
	@cmake $(call generator,$(BUILD)) -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release \
	  -DPython3_EXECUTABLE=$(PYTHON) -DCMAKE_INSTALL_PREFIX=$(PREFIX) $(CMAKE_FLAGS) >/dev/null

build: configure
	@cmake --build $(BUILD) -j $(JOBS)

# The demo needs the tool and the Python module (its report) only: no tests, no benchmarks.
demo: configure
	@cmake --build $(BUILD) -j $(JOBS) --target uavkf_cli uavkf_python
	@$(BUILD)/bin/uavkf demo

# The whole suite (library tests, the tool's tests, the example, the install test) in one
# build under AddressSanitizer + UndefinedBehaviorSanitizer with Eigen's own assertions on
# (no NDEBUG): one sanitized build instead of a Release and a sanitized one keeps `make test`
# well inside CI's budget on 2 cores. -O0 without debug info (-g1's line tables cost 9% of a
# test source's compile: 29.2 against 26.5 s for test_filter_equivalence.cpp; a sanitizer
# report still names the functions, and for its file:line the build folder can be configured
# again with -DCMAKE_CXX_FLAGS_DEBUG="-O0 -g1"), with the simulator, the INS, the readers, the
# tool and the Monte Carlo, nav and allocation test groups at -O1 (CMakeLists.txt,
# apps/uavkf/CMakeLists.txt, tests/CMakeLists.txt). Clang builds it: on this
# Eigen-heavy code it compiles the sanitized build in half GCC's time (measured: 16 against 33
# CPU-minutes), and the suite then runs under both compilers: the Release build is GCC's,
# what `make demo` and `make bench` build; `make test-release` runs the suite on it too.
SANITIZE_CXX ?= clang++
# The readers' libFuzzer targets (fuzz/) are built and run, for UAVKF_FUZZ_SECONDS each, by
# the clang-built suite; `make fuzz` runs them for FUZZ_SECONDS each.
fuzz_flags = $(if $(findstring clang,$(SANITIZE_CXX)),-DUAVKF_FUZZ=ON)
test: test-configure
	@cmake --build $(ASAN) -j $(JOBS) --target uavkf_test_programs
	@cd $(ASAN) && ctest --output-on-failure -j $(JOBS)

test-configure: deps
	@cmake $(call generator,$(ASAN)) -S . -B $(ASAN) -DCMAKE_CXX_COMPILER=$(SANITIZE_CXX) -DPython3_EXECUTABLE=$(PYTHON) \
	  -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-O0 -g0" -DUAVKF_SANITIZE=ON \
	  -DUAVKF_BUILD_BENCHMARKS=OFF -DUAVKF_BUILD_APPS=ON -DUAVKF_BUILD_EXAMPLES=ON \
	  $(fuzz_flags) $(CMAKE_FLAGS) >/dev/null

# The fuzz targets alone, longer (FUZZ_SECONDS each, one at a time: each uses a core), on the
# suite's build.
FUZZ_SECONDS ?= 600
fuzz: test-configure
	@cmake --build $(ASAN) -j $(JOBS) --target uavkf_fuzzers
	@cd $(ASAN) && UAVKF_FUZZ_SECONDS=$(FUZZ_SECONDS) ctest --output-on-failure -L fuzz

# The hostile-input corpus (scripts/hostile/corpus.py, regenerated on each run) on the
# Release tool, each case under a 4 GB address-space limit and 60 s.
hostile: configure
	@cmake --build $(BUILD) -j $(JOBS) --target uavkf_cli uavkf_python
	@$(PYTHON) scripts/hostile/corpus.py $(BUILD)/hostile --tool $(BUILD)/bin/uavkf --python $(PYTHON) \
	  --pythonpath $(BUILD)/python --shared ../shared/data

# The soaks at full length on the Release build: 10^7 steps of every filter and policy.
SOAK_STEPS ?= 10000000
soak: configure
	@cmake --build $(BUILD) -j $(JOBS) --target test_integration
	@UAVKF_SOAK_STEPS=$(SOAK_STEPS) $(BUILD)/bin/test_integration --gtest_filter='Soak.*'

# The same suite on the optimised Release build (what users run).
test-release: configure
	@cmake --build $(BUILD) -j $(JOBS) --target uavkf_test_programs
	@cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

bench: configure
	@cmake --build $(BUILD) -j $(JOBS) --target uavkf_bench
	@mkdir -p $(BUILD)/bench
	@$(BUILD)/bin/uavkf_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true \
	  --benchmark_out=$(BUILD)/bench/results.json --benchmark_out_format=json

INSTALLED = uavkf_eval uavkf_nav uavkf_sim uavkf_io uavkf_cli uavkf_python
# The library, its CMake package, the tool and the Python package, under PREFIX.
install: configure
	@cmake --build $(BUILD) -j $(JOBS) --target $(INSTALLED)
	@cmake --install $(BUILD)

clean:
	rm -rf $(BUILD) $(ASAN)
