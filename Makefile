# Front door: `make demo` and `make test` install what is missing, build, and run.
BUILD ?= build
BUILD_TYPE ?= Release
JOBS ?= $(shell nproc)
DATA ?=

.PHONY: all deps build build-sanitize test test-sanitize test-tsan test-scalar fuzz demo install testvectors bench bench-python charts clean

all: build

# Open MPI is part of the core set: `wvol render` runs under mpirun, and ctest checks it.
# zfp, zstd, gnuplot and VTK too: ctest runs the peers, the benchmarks and the charts.
# Chromium: ctest drives `wvol view` through a headless browser. pybind11 and pytest: the
# Python module and its tests; ParaView: its reader's test.
deps:
	@scripts/install-deps.sh core mpi interop bench browser python paraview

$(BUILD)/CMakeCache.txt: | deps
	@cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=$(BUILD_TYPE) > $(BUILD).configure.log 2>&1 || { cat $(BUILD).configure.log; exit 1; }

build: deps $(BUILD)/CMakeCache.txt
	@cmake --build $(BUILD) -j$(JOBS) -- --no-print-directory

test: build
	@cd $(BUILD) && ctest --output-on-failure -j$(JOBS)

# Sanitizers and fuzzing share one clang build, build-asan: AddressSanitizer and
# UndefinedBehaviorSanitizer everywhere, the libraries the fuzz targets link (codec,
# formats, render) instrumented for libFuzzer's coverage, and the fuzz targets beside the
# tests. `make test-sanitize` runs the ctest in it but for the tests labelled release-only
# (tests/CMakeLists.txt: the big-volume guard, which `make test` runs), and `make fuzz`
# fuzzes from it, so CI compiles the sanitized tree once. -O1 with line tables
# only: reports still name file and line, and the build takes half the time of -O2 -g.
SANITIZE_FLAGS = -O1 -g1
build-asan/CMakeCache.txt: | deps
	@scripts/install-deps.sh fuzz
	@CC=clang CXX=clang++ cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DWVOL_SANITIZE=ON \
	  -DWVOL_FUZZ_INSTRUMENT=ON -DWVOL_BUILD_FUZZERS=ON \
	  "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=$(SANITIZE_FLAGS)" "-DCMAKE_C_FLAGS_RELWITHDEBINFO=$(SANITIZE_FLAGS)" \
	  > build-asan.configure.log 2>&1 || { cat build-asan.configure.log; exit 1; }

build-sanitize: deps build-asan/CMakeCache.txt
	@cmake --build build-asan -j$(JOBS) -- --no-print-directory

test-sanitize: build-sanitize
	@cd build-asan && ctest --output-on-failure -j$(JOBS) -LE release-only

# The concurrent-reader and multi-threaded codec tests under ThreadSanitizer.
TSAN_TESTS = *eight threads*,*thread count*,*any thread count*,*1 and 2 threads*
test-tsan: deps
	@cmake -S . -B build-tsan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DWVOL_TSAN=ON \
	  "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=$(SANITIZE_FLAGS)" "-DCMAKE_C_FLAGS_RELWITHDEBINFO=$(SANITIZE_FLAGS)" \
	  > build-tsan.configure.log 2>&1 || { cat build-tsan.configure.log; exit 1; }
	@cmake --build build-tsan -j$(JOBS) --target wvol_tsan_tests -- --no-print-directory
	@TSAN_OPTIONS=halt_on_error=1 build-tsan/tests/wvol_tsan_tests --test-case='$(TSAN_TESTS)'

# The whole suite on a build without the renderer's AVX2 kernel (CMake WVOL_SIMD=OFF): what
# a CPU without AVX2 runs. ctest render_simd then reports a skip.
test-scalar: deps
	@cmake -S . -B build-scalar -DCMAKE_BUILD_TYPE=Release -DWVOL_SIMD=OFF > build-scalar.configure.log 2>&1 || { cat build-scalar.configure.log; exit 1; }
	@cmake --build build-scalar -j$(JOBS) -- --no-print-directory
	@cd build-scalar && ctest --output-on-failure -j$(JOBS)

# Every libFuzzer target for SECONDS each (as many at once as there are cores), from its
# corpus, its crashes and its seeds; a finding fails the run.
SECONDS ?= 60
fuzz: build-sanitize
	@fuzz/run.sh build-asan $(SECONDS)

# The main job on the built-in phantom (or DATA=path/to/volume.nhdr).
demo: build
	@scripts/demo.sh $(BUILD) $(DATA)

# The tools, the libraries and their CMake package under PREFIX (default /usr/local), and
# the Python package where Debian's /usr/bin/python3 imports it (python/CMakeLists.txt).
PREFIX ?= /usr/local
install: build
	@cmake --install $(BUILD) --prefix $(PREFIX)

# Regenerates the golden .wvol files and must-fail inputs.
testvectors: build
	@$(BUILD)/tests/wvol_make_testvectors formats/testvectors

# Peer comparisons need zstd, zfp and gnuplot: install them, then reconfigure so zfp is found.
bench: build
	@scripts/install-deps.sh bench
	@scripts/install-vtk91.sh
	@cmake -S . -B $(BUILD) > /dev/null && cmake --build $(BUILD) -j$(JOBS) -- --no-print-directory
	@bench/codec.sh $(BUILD)
	@bench/access.sh $(BUILD)

# Python slicing: the wvol module against a numpy memmap, h5py (hdf5plugin filters), zarr and
# zfpy on vhm_head and a 1024³ phantom, into bench/results/python-access.{md,json} (about 15
# minutes from nothing; work files in PYBENCH_WORK, reused by the next run). PYBENCH_ARGS
# passes options, e.g. PYBENCH_ARGS='--datasets vhm_head' for a run of a few minutes.
PYBENCH_WORK ?= /tmp/wvol-pybench
PYBENCH_ARGS ?=
bench-python:
	@scripts/install-deps.sh python pybench
	@$(MAKE) --no-print-directory build
	@PYTHONPATH=$(BUILD)/python WVOL_TOOL=$(BUILD)/cli/wvol /usr/bin/python3 bench/python_access.py \
	  --work $(PYBENCH_WORK) $(PYBENCH_ARGS)

# wvol beside zfp and zstd on the real volumes: bench/charts/results-NAME.{csv,json} and
# the charts rd-, speed- and maxerr-NAME.{png,svg}, per dataset (REPEAT runs each); the
# stability table, bench/results/stability.{md,csv,json}; and size against a guaranteed
# maximum error, bench/results/bound-NAME.csv and bench/charts/bound-NAME.{png,svg}.
REPEAT ?= 3
CHART_DATA = ../shared/data/vhm_head.nhdr ../shared/data/cthead.nhdr
charts: build
	@scripts/install-deps.sh bench
	@scripts/install-vtk91.sh
	@cmake -S . -B $(BUILD) > /dev/null && cmake --build $(BUILD) -j$(JOBS) -- --no-print-directory
	@$(BUILD)/cli/wvol report --stability --out bench/results -f > /dev/null
	@for f in $(CHART_DATA); do \
	  if [ -f "$$f" ]; then \
	    $(BUILD)/cli/wvol report "$$f" --sweep 1,2,3,5,7,10,15,20 --out bench/charts --repeat $(REPEAT) -f || exit 1; \
	  else \
	    echo "charts: $$f not found, skipping it" >&2; \
	  fi; \
	done
	@bench/bound.sh $(BUILD)

clean:
	rm -rf $(BUILD) $(BUILD).configure.log build-asan* build-tsan* out
