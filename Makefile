# Thin wrapper over CMake. `make test` = deps + build + every test.
BUILD ?= build
JOBS ?= $(shell nproc 2>/dev/null || echo 2)
CMAKE_FLAGS ?=

# Debian packages the build, the tests and the figures need (docs/dependencies.md).
DEB_PACKAGES := cmake g++ make pkg-config libeigen3-dev libcli11-dev libtomlplusplus-dev \
  nlohmann-json3-dev libboost-dev libgtest-dev libbenchmark-dev python3-numpy python3-matplotlib

.PHONY: all deps build test reproduce bench clean

all: build

deps:
	@bash scripts/deps.sh $(DEB_PACKAGES)

build: deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release $(CMAKE_FLAGS)
	cmake --build $(BUILD) -j $(JOBS)

test: build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

reproduce: build
	$(BUILD)/bin/maglev reproduce --out out/reproduce

# Benchmarks on one core, five repetitions, medians (docs/performance.md).
bench: build
	taskset -c 0 $(BUILD)/bin/maglev_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true \
	  --benchmark_out=$(BUILD)/bench.json --benchmark_out_format=json
	@echo "JSON: $(BUILD)/bench.json"

clean:
	rm -rf $(BUILD)
