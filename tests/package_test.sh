#!/usr/bin/env bash
# The installed package from the outside: `cmake --install`, then a separate CMake project
# that finds it with find_package(wvol) and links wvol::codec, wvol::formats and
# wvol::render, and a codec-only program built with nothing but pkg-config.
# Usage: package_test.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$(cd "$1" && pwd)
src=$(cd "$2" && pwd)
work="$build/package-test"
rm -rf "$work"
mkdir -p "$work"
cmake --install "$build" --prefix "$work/prefix" > "$work/install.log"

cmake -S "$src/tests/package" -B "$work/consumer" -DCMAKE_PREFIX_PATH="$work/prefix" \
  -DCMAKE_BUILD_TYPE=Release > "$work/configure.log" 2>&1 || { cat "$work/configure.log"; exit 1; }
cmake --build "$work/consumer" > "$work/build.log" 2>&1 || { cat "$work/build.log"; exit 1; }
"$work/consumer/consumer" "$work/consumer.nrrd"
[[ -s $work/consumer.nrrd ]] || { echo "consumer wrote no NRRD"; exit 1; }

pc_dir=$(dirname "$(find "$work/prefix" -name wvol-codec.pc | head -1)")
[[ -f $pc_dir/wvol-codec.pc ]] || { echo "no wvol-codec.pc installed"; exit 1; }
flags=$(PKG_CONFIG_PATH="$pc_dir" pkg-config --static --cflags --libs wvol-codec)
${CXX:-c++} -std=c++20 "$src/tests/package/codec_only.cpp" -o "$work/codec_only" $flags
"$work/codec_only"
echo "package: find_package(wvol) and pkg-config wvol-codec both work from $work/prefix"
