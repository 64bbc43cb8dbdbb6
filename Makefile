# gyrocal: make demo | make test | make python | make install | make bench | make asan | make fuzz
# Each target installs missing Debian packages first (scripts/install-deps), then configures and builds.
JOBS ?= $(shell nproc)
BUILD := build/release

FUZZ_SECONDS ?= 60

.PHONY: all deps build demo test python install bench bench-day asan asan-build fuzz lint clean

all: build

deps:
	@scripts/install-deps

build: deps
	@cmake --preset release >/dev/null
	@cmake --build --preset release -j $(JOBS)

demo: build
	$(BUILD)/gyrocal demo --out demo-out --seed 1

test: build
	ctest --preset release -j $(JOBS)

# The Python module alone: build/release/python/gyrocal (PYTHONPATH=build/release/python).
python: deps
	@cmake --preset release >/dev/null
	@cmake --build --preset release -j $(JOBS) --target gyrocal_python

# The program, the library and the Python module under PREFIX (default /usr/local, where Debian's
# python3 finds the module: /usr/local/lib/python3.X/dist-packages).
PREFIX ?= /usr/local
install: build
	@cmake -S . -B $(BUILD) -DCMAKE_INSTALL_PREFIX=$(PREFIX) >/dev/null
	@cmake --build $(BUILD) -j $(JOBS)
	$(if $(filter 0,$(shell id -u)),,sudo) cmake --install $(BUILD)

bench-deps:
	@scripts/install-deps --bench

bench: bench-deps build
	$(BUILD)/bench/gyrocal_bench --benchmark_min_time=0.5
	bench/compare_read.sh $(BUILD)
	bench/compare_nn.sh $(BUILD)
	bench/compare_allan.sh $(BUILD)
	bench/compare_multiposition.sh $(BUILD)
	bench/compare_binary_read.sh $(BUILD)
	bench/compare_python.sh $(BUILD) $(ALLANTOOLS_DIR)

bench-day: bench-deps build
	bench/allan_day.sh $(BUILD)
	bench/segment_day.sh $(BUILD)

# The whole test suite under AddressSanitizer and UndefinedBehaviorSanitizer (clang).
asan-build: deps
	@cmake --preset asan >/dev/null
	@cmake --build --preset asan -j $(JOBS)

asan: asan-build
	ctest --preset asan -j $(JOBS)

# Every reader's libFuzzer target for FUZZ_SECONDS each, in the same sanitizer build.
fuzz: asan-build
	tests/fuzz/run.sh build/asan $(FUZZ_SECONDS)

lint: build
	tests/lint.sh . $(BUILD)

clean:
	rm -rf build demo-out
