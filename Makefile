# Front door. `make demo` and `make test` work on a fresh Debian machine: both run the setup
# script first (it installs nothing when all packages are present).
BUILD ?= build
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?=

.PHONY: setup configure build test demo install-example bench asan-test fuzz format clean

setup:
	@./scripts/setup.sh

$(BUILD)/build.ninja: | setup
	cmake -S . -B $(BUILD) -G Ninja $(CMAKE_FLAGS)

configure: $(BUILD)/build.ninja

build: setup configure
	cmake --build $(BUILD) -j $(JOBS)

test: build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

demo: build
	./scripts/demo.sh $(BUILD)

# The installed package as a user sees it: installs into INSTALL_PREFIX, then configures, builds
# and runs demos/example against it with CMAKE_PREFIX_PATH (docs/library.md).
INSTALL_PREFIX ?= $(BUILD)/install
install-example: build
	cmake --install $(BUILD) --prefix $(INSTALL_PREFIX)
	cmake -S demos/example -B $(BUILD)/example -G Ninja -DCMAKE_PREFIX_PATH=$(abspath $(INSTALL_PREFIX))
	cmake --build $(BUILD)/example
	$(BUILD)/example/mpdm_example

bench: build
	./scripts/bench.sh $(BUILD)

# Unit tests under AddressSanitizer + UndefinedBehaviorSanitizer (integration tests too: they skip
# themselves when the data directory is absent). Without the libtorch peer, whose library is not
# instrumented, the slow-labelled tests, and the three longest runs on real data, which make test
# runs in Release: the recorded closed loop on highD (350 s under the sanitizers, 5 s in Release)
# and the two whole calibrations (50 s and 44 s; their fits and readers run under the sanitizers
# in calibration_test on synthetic data).
asan-test: setup
	cmake -S . -B $(BUILD)-asan -G Ninja -DCMAKE_BUILD_TYPE=Debug -DMPDM_SANITIZE=ON \
	  -DMPDM_BUILD_BENCHMARKS=OFF -DMPDM_TORCH_PEER=OFF $(CMAKE_FLAGS)
	cmake --build $(BUILD)-asan -j $(JOBS)
	cd $(BUILD)-asan && LSAN_OPTIONS=suppressions=$(CURDIR)/scripts/lsan.supp \
	  ctest --output-on-failure -j $(JOBS) -LE slow -E '^(RecordedClosedLoopIntegrationTest|CalibrationTest)\.'

# Bounded libFuzzer runs of every fuzz target (scripts/fuzz.sh; FUZZ_SECONDS per target, default 30).
FUZZ_SECONDS ?= 30
fuzz: setup
	CC=clang CXX=clang++ cmake -S . -B $(BUILD)-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
	  -DMPDM_BUILD_FUZZERS=ON -DMPDM_BUILD_BENCHMARKS=OFF -DMPDM_TORCH_PEER=OFF
	cmake --build $(BUILD)-fuzz --target fuzzers -j $(JOBS)
	./scripts/fuzz.sh $(BUILD)-fuzz $(FUZZ_SECONDS)

format:
	git ls-files '*.cc' '*.h' | xargs clang-format -i

clean:
	rm -rf $(BUILD) $(BUILD)-asan $(BUILD)-fuzz
