# Front door: `make demo` and `make test` install what is missing, build, and run.
BUILD ?= build
BUILD_TYPE ?= Release
JOBS ?= $(shell nproc)
DATA ?=

.PHONY: all deps build test demo testvectors bench clean

all: build

deps:
	@scripts/install-deps.sh core

$(BUILD)/CMakeCache.txt: | deps
	@cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=$(BUILD_TYPE) > $(BUILD).configure.log 2>&1 || { cat $(BUILD).configure.log; exit 1; }

build: deps $(BUILD)/CMakeCache.txt
	@cmake --build $(BUILD) -j$(JOBS) -- --no-print-directory

test: build
	@cd $(BUILD) && ctest --output-on-failure -j$(JOBS)

# The main job on the built-in phantom (or DATA=path/to/volume.nhdr).
demo: build
	@scripts/demo.sh $(BUILD) $(DATA)

# Regenerates the golden .wvol files and must-fail inputs.
testvectors: build
	@$(BUILD)/tests/wvol_make_testvectors formats/testvectors

bench: build
	@scripts/install-deps.sh bench
	@bench/codec.sh $(BUILD)

clean:
	rm -rf $(BUILD) $(BUILD).configure.log out
