#!/usr/bin/env bash
# Source coverage that a fuzz corpus reaches: builds the replay mains with clang's
# source-based coverage (no sanitizers) in BUILD, replays CORPUS_ROOT/TARGET (default: the
# scratch corpora `make fuzz` grows, BUILD_FUZZ/corpus) plus the committed seeds, and
# prints llvm-cov's line and region coverage of the files each target exists to test.
# Usage: [TARGETS="t1 t2"] fuzz/coverage.sh [BUILD] [CORPUS_ROOT]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build-fuzzcov}
corpus_root=${2:-build-asan/corpus}
llvm_cov=$(command -v llvm-cov-14 || command -v llvm-cov)
llvm_profdata=$(command -v llvm-profdata-14 || command -v llvm-profdata)
flags="-fprofile-instr-generate -fcoverage-mapping"
CC=clang CXX=clang++ cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DWVOL_BUILD_TESTS=OFF \
  -DWVOL_BUILD_FUZZERS=OFF -DWVOL_WITH_MPI=OFF "-DCMAKE_C_FLAGS=$flags" "-DCMAKE_CXX_FLAGS=$flags" \
  "-DCMAKE_EXE_LINKER_FLAGS=-fprofile-instr-generate" > "$build.configure.log" 2>&1 \
  || { cat "$build.configure.log"; exit 1; }
reader="codec/src/read_header.cpp codec/src/read_tables.cpp codec/src/open.cpp codec/src/expand_record.cpp"
declare -A sources=(
  [decode_fuzzer]="$reader"
  [access_fuzzer]="$reader codec/src/access.cpp"
  [roundtrip_fuzzer]="codec/src/encode.cpp codec/src/encode_lossy.cpp codec/src/threshold.cpp codec/src/scene_encode.cpp codec/src/write_record.cpp $reader"
  [nrrd_fuzzer]="formats/io/src/nrrd.cpp formats/io/src/inflate.cpp"
  [tf_fuzzer]="render/src/transfer_function.cpp render/src/tf_paraview.cpp render/src/tf_slicer.cpp render/src/tf_table.cpp render/src/tf_util.cpp render/src/vtk_curve.cpp"
  [metaimage_fuzzer]="formats/io/src/metaimage.cpp formats/io/src/inflate.cpp"
  [nifti_fuzzer]="formats/io/src/nifti.cpp formats/io/src/inflate.cpp"
  [dicom_fuzzer]="formats/io/src/dicom.cpp formats/io/src/dicom_structure.cpp formats/io/src/dicom_slice.cpp formats/io/src/dicom_arrange.cpp formats/io/src/dicom_pixels.cpp"
)
for t in ${TARGETS:-decode_fuzzer access_fuzzer roundtrip_fuzzer nrrd_fuzzer tf_fuzzer metaimage_fuzzer nifti_fuzzer dicom_fuzzer}; do
  cmake --build "$build" -j"$(nproc)" --target "${t}_replay" -- --no-print-directory > /dev/null
  dirs=(fuzz/corpus/$t)
  if [[ -d $corpus_root/$t ]]; then
    # A snapshot: a fuzzer still running there replaces files as it reduces them.
    rm -rf "$build/snapshot-$t" && mkdir -p "$build/snapshot-$t"
    cp "$corpus_root/$t"/* "$build/snapshot-$t/" 2> /dev/null || true
    dirs+=("$build/snapshot-$t")
  fi
  [[ $t == decode_fuzzer ]] && dirs+=(formats/testvectors/v[0-9]* formats/testvectors/must-fail)
  rm -f "$build/$t.profraw"
  LLVM_PROFILE_FILE="$build/$t.profraw" "$build/fuzz/${t}_replay" "${dirs[@]}" > /dev/null
  "$llvm_profdata" merge -sparse "$build/$t.profraw" -o "$build/$t.profdata"
  files=()
  for f in ${sources[$t]}; do [[ -f $f ]] && files+=("$f"); done
  echo "== $t ($(find "${dirs[@]}" -type f | wc -l) inputs)"
  "$llvm_cov" report "$build/fuzz/${t}_replay" -instr-profile="$build/$t.profdata" "${files[@]}" \
    | grep -E "\.cpp |^TOTAL" | awk "{n = split(\$1, p, \"/\"); printf \"  %-24s regions %s  lines %s\\n\", p[n], \$4, \$10}"
done
