#!/usr/bin/env bash
# A volume larger than the memory it may use: a generated 2 GiB head (1024^3 int16, written
# slab by slab by wvol phantom) encoded with --stream under a 512 MiB address-space limit
# (ulimit -v), lossy (two or three passes, holding more than the lossless encode's one), the file
# then validated whole, and a raw file cut in the middle refused with one line and no
# output. Skipped (exit 77) where
# the tools cannot start under such a limit (sanitizer builds) or the disk lacks 5 GiB.
# Usage: stream_memory_test.sh BIN_DIR
set -uo pipefail
bin=$(cd "$1" && pwd)
here=$(cd "$(dirname "$0")" && pwd)
source "$here/lib.sh"

(ulimit -v 524288; "$bin/wvol-encode" --help > /dev/null 2>&1) ||
  skip_all "the tools cannot start under a 512 MiB address-space limit here (a sanitizer build?)"
free_kb=$(df -Pk . | awk 'NR == 2 { print $4 }')
[[ $free_kb -ge 5242880 ]] || skip_all "needs 5 GiB free in $(pwd), has $((free_kb / 1024)) MiB"

expect_ok "phantom writes a 2 GiB volume slab by slab" "$bin/wvol" phantom -o big.raw --size 1024 -q
[[ $(stat -c %s big.raw) -eq 2147483648 ]] && ok "2 GiB of voxels" || bad "2 GiB of voxels" "$(stat -c %s big.raw)"
raw=(--dims 1024 1024 1024 --type i16)
(ulimit -v 524288; "$bin/wvol-encode" big.raw "${raw[@]}" -o big.wvol -q --stream --keep 7) 2> err.txt &&
  ok "--stream --keep 7 of 2 GiB under ulimit -v 512 MiB" || bad "--stream under ulimit -v 512 MiB" "$(head -c 300 err.txt)"
expect_ok "the streamed file validates" "$bin/wvol" check big.wvol
# The file is cut after slice 600: the first pass reads past it.
truncate -s $((1024 * 1024 * 2 * 600)) big.raw
mv big.raw cut.raw
expect_fail "a raw file cut in the middle is refused" 1 "cut.raw: file has 1258291200 bytes" \
  "$bin/wvol-encode" cut.raw "${raw[@]}" -o cut.wvol --stream --keep 7
[[ ! -e cut.wvol ]] && ok "no output from the cut file" || bad "no output from the cut file"
rm -f cut.raw big.wvol
no_temp_files "no temporary left"
finish
