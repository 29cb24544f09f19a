#!/usr/bin/env bash
# Command-line behaviour: exit codes, one-line errors naming the file, no partial or
# overwritten outputs, bit-exact round trips, JSON fields.
# Usage: cli_test.sh BIN_DIR TESTVECTORS_DIR
set -uo pipefail
bin=$(cd "$1" && pwd)
vectors=$2
here=$(cd "$(dirname "$0")" && pwd)
source "$here/lib.sh"

# ---- round trips ----
expect_ok "phantom writes raw" "$bin/wvol" phantom -o head.raw --size 40 -q
expect_ok "phantom writes nrrd" "$bin/wvol" phantom -o head.nrrd --size 40 -q
expect_ok "lossless encode of raw input" "$bin/wvol-encode" head.raw --dims 40 40 40 --type i16 -o ll.wvol --lossless -q
expect_ok "lossless decode to raw" "$bin/wvol-decode" ll.wvol -o back.raw -q
if cmp -s head.raw back.raw; then ok "lossless CLI round trip is bit-exact"; else bad "lossless CLI round trip is bit-exact"; fi
expect_ok "subcommand spelling works too" "$bin/wvol" decode ll.wvol -o back2.nhdr -q
if [[ -f back2.nhdr && -f back2.raw ]] && cmp -s head.raw back2.raw; then ok "detached nhdr output"; else bad "detached nhdr output"; fi
expect_ok "region decode" "$bin/wvol-decode" ll.wvol -o slab.raw --region 0:40,0:40,10:12 -q
[[ $(stat -c %s slab.raw) -eq 6400 ]] && cmp -s -n 6400 -i 32000:0 head.raw slab.raw && ok "region equals the slab of the original" || bad "region equals the slab of the original"
expect_ok "level 2 decode" "$bin/wvol-decode" ll.wvol -o lod2.nrrd --level 2 -q
# Each level-2 value is the mean of a 4^3 cell, so the first sits at (1.5, 1.5, 1.5).
grep -aq "sizes: 10 10 10" lod2.nrrd && grep -aq "space directions: (4,0,0) (0,4,0) (0,0,4)" lod2.nrrd &&
  grep -aq "space origin: (1.5,1.5,1.5)" lod2.nrrd && ok "level 2 has a quarter of the size, 4x the spacing, the cell centre as origin" || bad "level 2 geometry" "$(head -c 300 lod2.nrrd)"
# A placed volume (NRRD space directions and origin) keeps its placement through encode,
# info and decode; a level-1 region's origin moves to the centre of its first 2x2x2 group.
{ printf 'NRRD0004\ntype: short\ndimension: 3\nsizes: 40 40 40\nspace: left-posterior-superior\n'
  printf 'space directions: (0,2,0) (-1,0,0) (0,0,3)\nspace origin: (10,20,30)\nendian: little\nencoding: raw\n\n'
  cat head.raw; } > placed.nrrd
expect_ok "encode a placed NRRD" "$bin/wvol-encode" placed.nrrd -o placed.wvol --lossless -q
expect_ok "info of a placed file" "$bin/wvol" info placed.wvol
grep -qF "format:      wvol 3.1" out.txt && grep -q "origin:      10 20 30 (LPS)" out.txt && ok "info shows format 3.1 and the origin" || bad "info shows format 3.1 and the origin" "$(cat out.txt)"
expect_ok "decode a placed file" "$bin/wvol-decode" placed.wvol -o placed-back.nrrd -q
grep -aq "space directions: (0,2,0) (-1,0,0) (0,0,3)" placed-back.nrrd && grep -aq "space origin: (10,20,30)" placed-back.nrrd && ok "decoded NRRD keeps directions and origin" || bad "decoded NRRD keeps directions and origin" "$(head -c 400 placed-back.nrrd)"
expect_ok "level-1 region of a placed file" "$bin/wvol-decode" placed.wvol -o placed-l1.nrrd --level 1 --region 2:10,0:20,1:20 -q
# first voxel at index (2*2+0.5, 0.5, 2*1+0.5): x axis (0,2,0), y (-1,0,0), z (0,0,3)
grep -aq "space directions: (0,4,0) (-2,0,0) (0,0,6)" placed-l1.nrrd && grep -aq "space origin: (9.5,29,37.5)" placed-l1.nrrd && ok "level-1 region origin and directions" || bad "level-1 region origin and directions" "$(head -c 400 placed-l1.nrrd)"
expect_fail "region outside the volume" 2 "outside the volume \(20x20x20 at level 1\)" "$bin/wvol-decode" ll.wvol -o x.raw --level 1 --region 0:21,0:1,0:1
expect_fail "malformed region" 2 "--region takes" "$bin/wvol-decode" ll.wvol -o x.raw --region 1:2
expect_ok "lossy encode with json" "$bin/wvol-encode" head.nrrd -o k7.wvol --keep 7 --json -q
for key in dims type keep_percent original_bytes file_bytes ratio bits_per_voxel encode_seconds psnr_db snr_db rmse max_abs_error; do
  grep -q "\"$key\":" out.txt || { bad "json has $key" "$(cat out.txt)"; continue; }
done
grep -q '"keep_percent":7' out.txt && ok "json keep_percent" || bad "json keep_percent" "$(cat out.txt)"
# Quality targets: the keep whose RMSE is the one asked for (within 1%), recorded in the file.
rmse7=$(grep -o '"rmse":[0-9.e+-]*' out.txt | cut -d: -f2)
target=$(awk -v r="$rmse7" 'BEGIN { printf "%.6g", r * 0.7 }')
expect_ok "encode to an RMSE target" "$bin/wvol-encode" head.nrrd -o rt.wvol --rmse "$target" --json -q
got=$(grep -o '"rmse":[0-9.e+-]*' out.txt | cut -d: -f2)
awk -v g="$got" -v t="$target" 'BEGIN { d = g / t - 1; exit !(d <= 0.01 && d >= -0.01) }' && grep -q "\"target_rmse\":$target" out.txt \
  && ok "RMSE target met within 1% ($got for $target)" || bad "RMSE target met within 1%" "$(cat out.txt)"
expect_ok "encode to a PSNR target" "$bin/wvol-encode" head.nrrd -o pt.wvol --psnr 50 --json -q
got=$(grep -o '"psnr_db":[0-9.e+-]*' out.txt | cut -d: -f2)
awk -v g="$got" 'BEGIN { exit !(g >= 49.95 && g <= 50.05) }' && ok "PSNR target met within 0.05 dB ($got)" || bad "PSNR target met" "$(cat out.txt)"
expect_fail "--rmse with --lossless is a usage error" 2 "" "$bin/wvol-encode" head.nrrd -o x.wvol --rmse 3 --lossless
expect_fail "--rmse with --keep is a usage error" 2 "" "$bin/wvol-encode" head.nrrd -o x.wvol --rmse 3 --keep 5
expect_ok "encode to a size target" "$bin/wvol-encode" head.nrrd -o st.wvol --size 20k --json -q
got=$(grep -o '"file_bytes":[0-9]*' out.txt | cut -d: -f2)
[ "$got" -le 20000 ] && [ "$got" -ge 19800 ] && ok "size target: $got bytes for 20k" || bad "size target within 1%, never over" "$(cat out.txt)"
expect_fail "--size with --ratio is a usage error" 2 "" "$bin/wvol-encode" head.nrrd -o x.wvol --size 20k --ratio 9
expect_ok "encode under a max-error bound" "$bin/wvol-encode" head.nrrd -o me.wvol --max-error 6 --json -q
grep -q '"max_error_bound":6' out.txt && ok "the bound is in the JSON" || bad "the bound is in the JSON" "$(cat out.txt)"
expect_ok "wvol check --against verifies the bound" "$bin/wvol" check me.wvol --against head.nrrd
grep -q "every voxel within 6 of head.nrrd" out.txt && ok "check --against says the bound holds" || bad "check --against says the bound holds" "$(cat out.txt)"
expect_ok "wvol info shows the bound" "$bin/wvol" info me.wvol
grep -q "every voxel within 6 (recorded bound)" out.txt && ok "info: recorded bound" || bad "info: recorded bound" "$(cat out.txt)"
expect_ok "a bounded report" "$bin/wvol" report head.nrrd me.wvol
grep -q "bound:       every voxel within 6: holds" out.txt && ok "report confirms the bound" || bad "report confirms the bound" "$(cat out.txt)"
expect_fail "--max-error with --lossless is a usage error" 2 "" "$bin/wvol-encode" head.nrrd -o x.wvol --max-error 2 --lossless
# --stream: the same file from the input read slab by slab; what it cannot do is refused.
"$bin/wvol-decode" ll.wvol -o head.mha -f -q
"$bin/wvol-decode" ll.wvol -o headll.nii.gz -f -q
{ printf 'NRRD0004\ntype: short\ndimension: 3\nsizes: 40 40 37\nendian: little\nencoding: raw\n\n'; head -c 118400 head.raw; } > deep.nrrd  # 37 slices
{ printf 'NRRD0004\ntype: short\ndimension: 3\nsizes: 40 40 40\nendian: little\nencoding: gzip\n\n'; gzip -c head.raw; } > headgz.nrrd
for args in "--keep 7" "--lossless" "--keep 3 --max-error 40" "--keep 5 --scene bone" "--keep 5 --scene bone --scene-spend"; do
  for in in head.nrrd headgz.nrrd deep.nrrd head.mha headll.nii.gz; do
    "$bin/wvol-encode" "$in" -o mem.wvol $args -f -q && "$bin/wvol-encode" "$in" -o str.wvol $args --stream -f -q &&
      cmp -s mem.wvol str.wvol && ok "--stream $args on $in: the same file" || bad "--stream $args on $in: the same file"
  done
done
"$bin/wvol-encode" head.raw --dims 40 40 40 --type i16 -o str.wvol --keep 7 --stream -f -q && cmp -s k7.wvol str.wvol &&
  ok "--stream of raw input: the same file" || bad "--stream of raw input: the same file"
# --memory: in memory when that fits, streamed when not, refused when neither fits (a
# 256^3 head: about 175 MB in memory, 30 MB streamed, by the encoder's bounds).
"$bin/wvol" phantom -o h256.nrrd --size 256 -q
"$bin/wvol-encode" h256.nrrd -o h256.wvol -q --keep 7
"$bin/wvol-encode" h256.nrrd -o mm.wvol -f -q --keep 7 --memory 400M --json > out.txt 2> err.txt &&
  grep -q '"stream":false' out.txt && grep -q '"memory_limit":400000000' out.txt && grep -q '"peak_rss_bytes":' out.txt &&
  cmp -s mm.wvol h256.wvol && ok "--memory 400M: in memory, the same file" || bad "--memory 400M: in memory" "$(cat out.txt err.txt)"
"$bin/wvol-encode" h256.nrrd -o mm.wvol -f -q --keep 7 --memory 100M --json > out.txt 2> err.txt &&
  grep -q '"stream":true' out.txt && cmp -s mm.wvol h256.wvol && ok "--memory 100M: streamed, the same file" || bad "--memory 100M: streamed" "$(cat out.txt err.txt)"
expect_fail "--memory too small for either" 1 "h256.nrrd: needs about .* streamed, above --memory" "$bin/wvol-encode" h256.nrrd -o x.wvol --keep 7 --memory 10M
expect_fail "--memory too small for options that need the whole volume" 1 "h256.nrrd: .*these options need the whole volume" "$bin/wvol-encode" h256.nrrd -o x.wvol --rmse 3 --memory 100M
rm -f h256.nrrd h256.wvol mm.wvol
expect_fail "--stream with a quality target is a usage error" 2 "need the whole volume" "$bin/wvol-encode" head.nrrd -o x.wvol --stream --rmse 3
expect_fail "--stream with a bound alone is a usage error" 2 "need the whole volume" "$bin/wvol-encode" head.nrrd -o x.wvol --stream --max-error 3
"$bin/wvol-decode" k7.wvol -o head.nii -f -q
"$bin/wvol-encode" head.nii -o mem.wvol --keep 7 -f -q && "$bin/wvol-encode" head.nii -o str.wvol --keep 7 --stream -f -q &&
  cmp -s mem.wvol str.wvol && ok "--stream of lossy NIfTI input: the same file" || bad "--stream of lossy NIfTI input: the same file"
mkdir -p series.d
expect_fail "--stream of an empty DICOM directory" 1 "series.d: no DICOM image slices in the directory" "$bin/wvol-encode" series.d -o x.wvol --stream
head -c 40000 head.raw > cut.raw
expect_fail "--stream of a raw file of the wrong size" 1 "cut.raw: file has 40000 bytes" "$bin/wvol-encode" cut.raw --dims 40 40 40 --type i16 -o x.wvol --stream
{ printf 'NRRD0004\ntype: short\ndimension: 3\nsizes: 40 40 40\nendian: little\nencoding: gzip\n\n'; gzip -c head.raw | head -c 20000; } > cutgz.nrrd
expect_fail "--stream of a gzip cut in the middle" 1 "cutgz.nrrd: .*gzip" "$bin/wvol-encode" cutgz.nrrd -o x.wvol --stream
[[ ! -e x.wvol ]] && ok "no output left by a failed stream" || bad "no output left by a failed stream"
no_temp_files "no temporary left by a failed stream"
"$bin/wvol-encode" head.nrrd -o ll2.wvol --lossless --json -q > out.txt 2>&1
grep -q '"keep_percent":null' out.txt && grep -q '"psnr_db":"inf"' out.txt && ok "json lossless: null keep, inf psnr" || bad "json lossless: null keep, inf psnr" "$(cat out.txt)"
"$bin/wvol-encode" head.nrrd -o s.wvol --keep 7 2> err.txt
[[ $(wc -l < err.txt) -eq 1 ]] && grep -q 'PSNR' err.txt && ! grep -q $'\r' err.txt && ok "one summary line, no progress bar off a terminal" || bad "one summary line" "$(cat -A err.txt | head -3)"
expect_ok "info" "$bin/wvol" info k7.wvol
grep -q "dims:        40 x 40 x 40" out.txt && ok "info shows dims" || bad "info shows dims" "$(cat out.txt)"
expect_ok "info --json" "$bin/wvol" info k7.wvol --json
grep -q '"memory_bytes"' out.txt && ok "info json" || bad "info json"
expect_ok "check" "$bin/wvol" check k7.wvol ll.wvol

# ---- usage errors: exit 2 ----
expect_fail "unknown option is a usage error" 2 "" "$bin/wvol-encode" head.nrrd -o x.wvol --bogus
expect_fail "missing -o is a usage error" 2 "" "$bin/wvol-encode" head.nrrd
expect_fail "--keep with --lossless is a usage error" 2 "" "$bin/wvol-encode" head.nrrd -o x.wvol --keep 5 --lossless
expect_fail "unknown subcommand" 2 "unknown command" "$bin/wvol" frobnicate
expect_fail "raw input without --type" 2 "--dims" "$bin/wvol-encode" head.raw --dims 40 40 40 -o x.wvol

# ---- never overwrite without -f ----
cp k7.wvol keep.wvol
expect_fail "refuses to overwrite" 1 "keep.wvol: already exists \(use -f" "$bin/wvol-encode" head.nrrd -o keep.wvol --lossless
cmp -s k7.wvol keep.wvol && ok "existing output untouched" || bad "existing output untouched"
expect_ok "overwrites with -f" "$bin/wvol-encode" head.nrrd -o keep.wvol --lossless -f -q
cmp -s ll2.wvol keep.wvol && ok "-f replaced the file" || bad "-f replaced the file"
expect_fail "decode refuses to overwrite" 1 "back.raw: already exists" "$bin/wvol-decode" ll.wvol -o back.raw

# ---- bad .wvol input: one line naming the file, exit 1 ----
size=$(stat -c %s k7.wvol)
head -c $((size - 1)) k7.wvol > trunc.wvol
expect_fail "truncated .wvol" 1 "trunc.wvol: .*truncated" "$bin/wvol-decode" trunc.wvol -o t.raw
head -c 100 k7.wvol > trunc2.wvol
expect_fail "truncated inside the header" 1 "trunc2.wvol: .*truncated" "$bin/wvol" info trunc2.wvol
cp k7.wvol flip.wvol
printf '\x55' | dd of=flip.wvol bs=1 seek=$((size - 20)) conv=notrunc status=none
expect_fail "flipped payload byte" 1 "flip.wvol: .*checksum" "$bin/wvol-decode" flip.wvol -o f.raw
cp k7.wvol flip2.wvol
printf '\x7f' | dd of=flip2.wvol bs=1 seek=40 conv=notrunc status=none
expect_fail "flipped header byte" 1 "flip2.wvol: .*checksum" "$bin/wvol" check flip2.wvol
cp k7.wvol magic.wvol
printf 'X' | dd of=magic.wvol bs=1 seek=1 conv=notrunc status=none
expect_fail "wrong magic" 1 "magic.wvol: not a .wvol file" "$bin/wvol" info magic.wvol
cp k7.wvol major.wvol
printf '\x04' | dd of=major.wvol bs=1 seek=8 conv=notrunc status=none
expect_fail "unknown major version" 1 "major.wvol: format version 4.0 is not supported" "$bin/wvol-decode" major.wvol -o m.raw
cp k7.wvol dims.wvol
printf '\xff\xff\xff\xff\xff\xff\xff\xff\xff\xff\xff\xff' | dd of=dims.wvol bs=1 seek=16 conv=notrunc status=none
expect_fail "dims whose product overflows" 1 "dims.wvol: dimensions 4294967295x4294967295x4294967295 exceed" "$bin/wvol" info dims.wvol
expect_fail "header above --max-voxels" 1 "k7.wvol: dimensions 40x40x40 exceed the limit of 1000 voxels" "$bin/wvol-decode" k7.wvol -o m.raw --max-voxels 1000
expect_fail "missing input file" 1 "nope.wvol: cannot open" "$bin/wvol" info nope.wvol
n=0
for f in "$vectors"/must-fail/*.wvol; do
  [[ -f $f ]] || continue
  "$bin/wvol" check "$f" > /dev/null 2> err.txt
  rc=$?
  [[ $rc -eq 1 && $(wc -l < err.txt) -eq 1 ]] && grep -q "$(basename "$f")" err.txt || { bad "must-fail $(basename "$f")" "exit $rc: $(cat err.txt)"; continue; }
  n=$((n + 1))
done
((n > 0)) && ok "every must-fail vector fails with one line ($n files)" || bad "must-fail vectors" "none found in $vectors/must-fail"

# ---- bad volume input ----
printf 'NRRD0004\ntype: short\ndimension: 3\nsizes: 4 4 4\nendian: little\nencoding: ascii\n\n1 2 3\n' > ascii.nrrd
expect_fail "NRRD unsupported encoding" 1 "ascii.nrrd: .*ascii" "$bin/wvol-encode" ascii.nrrd -o x.wvol
printf 'NRRD0004\ntype: double\ndimension: 3\nsizes: 4 4 4\nendian: little\nencoding: raw\n\n' > dbl.nrrd
expect_fail "NRRD unsupported type" 1 "dbl.nrrd: .*double" "$bin/wvol-encode" dbl.nrrd -o x.wvol
printf 'NRRD0004\ntype: short\ndimension: 3\nsizes: 4 4 4\nendian: little\nencoding: raw\ndata file: short.raw\n' > short.nhdr
head -c 100 head.raw > short.raw
expect_fail "NRRD data file shorter than its sizes" 1 "short.nhdr: data file short.raw has 100 bytes, sizes need 128" "$bin/wvol-encode" short.nhdr -o x.wvol
expect_fail "raw size does not match dims" 1 "head.raw: .*" "$bin/wvol-encode" head.raw --dims 40 40 39 --type i16 -o x.wvol
printf 'NRRD0004\ntype: short\ndimension: 3\nsizes: 100000 100000 100000\nendian: little\nencoding: raw\ndata file: short.raw\n' > huge.nhdr
expect_fail "NRRD above --max-voxels" 1 "huge.nhdr: .*" "$bin/wvol-encode" huge.nhdr -o x.wvol
# float32 with NaN: 2x2x2 floats, one NaN at (1, 0, 1).
printf '\x00\x00\x80\x3f%.0s' 1 2 3 4 5 > nan.raw
printf '\x00\x00\xc0\x7f' >> nan.raw
printf '\x00\x00\x80\x3f%.0s' 1 2 >> nan.raw
expect_ok "NaN in lossy float input is coded exactly" "$bin/wvol-encode" nan.raw --dims 2 2 2 --type f32 -o nanl.wvol --keep 5 -q
expect_ok "lossy NaN decode" "$bin/wvol-decode" nanl.wvol -o nanl_back.raw -q
cmp -s nan.raw nanl_back.raw && ok "lossy NaN block bit-exact" || bad "lossy NaN block bit-exact"
expect_ok "NaN kept by lossless float" "$bin/wvol-encode" nan.raw --dims 2 2 2 --type f32 -o nan.wvol --lossless -q
expect_ok "NaN lossless decode" "$bin/wvol-decode" nan.wvol -o nan_back.raw -q
cmp -s nan.raw nan_back.raw && ok "NaN bit-exact" || bad "NaN bit-exact"
[[ ! -e x.wvol ]] && ok "no output after failures" || bad "no output after failures"
no_temp_files "no temp files left behind"

# ---- a full disk: a file-size limit turns the write into a clean error ----
(ulimit -f 8; "$bin/wvol-encode" head.nrrd -o big.wvol --lossless -q) 2> err.txt
rc=$?
[[ $rc -eq 1 && ! -e big.wvol ]] && grep -q "big.wvol: .*file size limit\|big.wvol: .*no space" err.txt && ok "file-size limit: clean error, nothing written" || bad "file-size limit" "exit $rc: $(cat err.txt)"
no_temp_files "no temp file after a full disk"

# ---- killed midway: the output is the old file or the whole new one, never a part, and
# no temporary outlives the next run ----
"$bin/wvol" phantom -o big.nrrd --size 160 -q
"$bin/wvol-encode" big.nrrd -o whole.wvol --lossless -q -T 1
old_or_whole() { cmp -s k7.wvol victim.wvol || cmp -s whole.wvol victim.wvol; }
intact=yes finished=0 strays=0
for delay in 0.02 0.05 0.1 0.15 0.2 0.3; do
  cp k7.wvol victim.wvol
  "$bin/wvol-encode" big.nrrd -o victim.wvol --lossless -f -q -T 1 & pid=$!
  sleep $delay
  kill -KILL $pid 2> /dev/null
  wait $pid 2> /dev/null && finished=$((finished + 1))
  old_or_whole || intact=no
  ls -a | grep -q '^\.victim\.wvol\.tmp\.' && strays=$((strays + 1))
done
[[ $intact == yes ]] && ok "SIGKILL at 6 moments: old or whole output ($finished finished first, $strays left a temporary)" || bad "SIGKILL leaves the old output intact"
expect_ok "the next run after SIGKILL" "$bin/wvol-encode" head.nrrd -o victim.wvol --keep 7 -f -q
no_temp_files "no temporary outlives the next run after SIGKILL"
intact=yes interrupted=0
for delay in 0.05 0.15 0.25; do
  cp k7.wvol victim.wvol
  "$bin/wvol-encode" big.nrrd -o victim.wvol --lossless -f -q -T 1 & pid=$!
  sleep $delay
  kill -INT $pid 2> /dev/null
  wait $pid 2> /dev/null
  rc=$?
  [[ $rc -eq 0 ]] && continue
  interrupted=$((interrupted + 1))
  [[ $rc -eq 130 ]] || intact="exit $rc"
  old_or_whole || intact="output neither old nor whole"
  ls -a | grep -q '\.tmp\.' && intact="temporary left"
done
[[ $intact == yes ]] && ok "SIGINT ($interrupted of 3 before the end): exit 130, old or whole output, no temporary" || bad "SIGINT removes the temporary" "$intact"

# ---- wvol report ----
json_ok() { if command -v python3 > /dev/null; then python3 -c 'import json, sys; json.load(open(sys.argv[1]))' "$1"; else grep -q '^{' "$1"; fi; }
expect_ok "report" "$bin/wvol" report head.nrrd k7.wvol
for key in "^RMSE:" "^max error:" "^mean error:" "^PSNR:" "^SNR:" "^ratio:.*bits/voxel" "^worst block: \([0-9]+, [0-9]+, [0-9]+\), voxels from" "^error histogram"; do
  grep -qE "$key" out.txt || bad "report prints $key" "$(head -5 out.txt)"
done
ok "report prints the figures"
expect_ok "report --json" "$bin/wvol" report head.nrrd k7.wvol --json
json_ok out.txt && grep -q '"worst_block"' out.txt && grep -q '"histogram"' out.txt && ok "report --json parses" || bad "report --json parses" "$(head -c 300 out.txt)"
"$bin/wvol" report head.nrrd ll2.wvol --json > out.txt 2>&1
grep -q '"psnr_db": "inf"' out.txt && grep -q '"rmse": 0' out.txt && ok "report of a lossless file: inf dB" || bad "report of a lossless file" "$(head -c 300 out.txt)"
expect_ok "report --slices" "$bin/wvol" report head.nrrd k7.wvol --slices slices
n=0
for p in axial coronal sagittal; do [[ $(head -c 4 "slices/$p.png" 2> /dev/null | tail -c 3) == PNG ]] && n=$((n + 1)); done
[[ $n -eq 3 ]] && grep -q "slices/axial.png z=20 +-" out.txt && ok "--slices writes 3 PNGs and a legend" || bad "--slices writes 3 PNGs" "$(ls slices; tail -1 out.txt)"
expect_fail "report refuses existing PNGs" 1 "slices/axial.png: already exists \(use -f" "$bin/wvol" report head.nrrd k7.wvol --slices slices
expect_ok "report --slices -f" "$bin/wvol" report head.nrrd k7.wvol --slices slices -f
"$bin/wvol" phantom -o p32.nrrd --size 32 -q
expect_fail "report dims mismatch" 1 "k7.wvol: holds 40x40x40 i16 but the original p32.nrrd is 32x32x32 i16" "$bin/wvol" report p32.nrrd k7.wvol
expect_fail "report without FILE or --sweep" 2 "give ORIGINAL and FILE.wvol" "$bin/wvol" report head.nrrd
expect_fail "--sweep without --out" 2 "--sweep needs --out" "$bin/wvol" report p32.nrrd --sweep 3
expect_ok "report --sweep" "$bin/wvol" report p32.nrrd --sweep 3,7 --out sweep --repeat 1 --no-charts -q
header="dataset,method,setting,tolerance,bytes,ratio,bits_per_voxel,rmse,psnr_db,snr_db,max_abs_error,encode_mbps_1t,encode_mbps_all,decode_mbps_1t,decode_mbps_all"
[[ $(head -1 sweep/results-p32.csv) == "$header" ]] && ok "sweep CSV header" || bad "sweep CSV header" "$(head -1 sweep/results-p32.csv)"
for row in "p32,wvol,keep=3," "p32,wvol,keep=7," "p32,wvol_lossless,lossless,,[0-9]+,[0-9.]+,[0-9.]+,0,inf,inf,0," "p32,wvol_zstd,keep=7," "p32,wvol_lossless_zstd,lossless,,[0-9]+,[0-9.]+,[0-9.]+,0,inf,inf,0," "p32,zstd,level=3," "p32,zstd,level=19,"; do
  grep -qE "^$row" sweep/results-p32.csv || bad "sweep CSV has $row" "$(cat sweep/results-p32.csv)"
done
have_zfp=1
grep -q '"zfp_version": null' sweep/results-p32.json && have_zfp=0
if ((!have_zfp)); then
  echo "# zfp not built in: no zfp rows to check"
else
  grep -qE '^p32,zfp,tol=' sweep/results-p32.csv && grep -qE '^p32,zfp_matched,keep=7,[0-9.e+]+,' sweep/results-p32.csv \
    && grep -qE '^p32,zfp_interp,keep=7,,' sweep/results-p32.csv \
    && ok "sweep CSV has zfp, zfp_matched and zfp_interp rows" || bad "sweep zfp rows" "$(grep zfp sweep/results-p32.csv)"
fi
json_ok sweep/results-p32.json && ok "sweep JSON parses" || bad "sweep JSON parses"
grep -q "Table 1" out.txt && grep -q "zfp_matched bytes" out.txt && ok "sweep prints its tables" || bad "sweep prints its tables" "$(head -5 out.txt)"
expect_fail "sweep refuses existing results" 1 "sweep/results-p32.csv: already exists \(use -f" "$bin/wvol" report p32.nrrd --sweep 3 --out sweep --repeat 1 --no-charts -q
expect_ok "sweep -f" "$bin/wvol" report p32.nrrd --sweep 3 --out sweep --repeat 1 --no-charts -q -f --name other_name
[[ -f sweep/results-other_name.csv ]] && ok "--name names the files" || bad "--name names the files" "$(ls sweep)"
PATH=/nonexistent "$bin/wvol" report p32.nrrd --sweep 3 --out nognuplot --repeat 1 -q > out.txt 2> err.txt
rc=$?
[[ $rc -eq 0 && -f nognuplot/results-p32.csv ]] && grep -q "gnuplot is not on PATH" err.txt && ok "sweep without gnuplot: one line, exit 0" || bad "sweep without gnuplot" "exit $rc: $(cat err.txt)"
expect_ok "report --stability" "$bin/wvol" report --stability --out stab
# Only zfp's rows turn NaN/Inf into numbers (make test installs no zfp); wvol's own
# failure, the overshoot on extreme floats at a low keep, shows either way.
failure="NaN/Inf turned into numbers"
((have_zfp)) || failure="extremes_f32 | wvol | keep=5 .*overshoots: max error > value range"
[[ -f stab/stability.md && -f stab/stability.csv ]] && grep -q "nan_inf_f32 | wvol | keep=5 " stab/stability.md &&
  grep -q "$failure" stab/stability.md && ok "stability table names each case and what went wrong" ||
  bad "stability table" "$(ls stab; head -5 stab/stability.md)"
expect_fail "report --stability refuses existing tables" 1 "stab/stability.md: already exists" "$bin/wvol" report --stability --out stab
expect_fail "report --stability takes no ORIGINAL" 2 "give no ORIGINAL" "$bin/wvol" report head.nrrd --stability
no_temp_files "no temp files after report"

# ---- phantom kinds ----
expect_ok "phantom --kind list" "$bin/wvol" phantom --kind list
grep -q "^nan_inf_f32 " out.txt && grep -q "^size_17x1x300 " out.txt && ok "phantom --kind list names the cases" || bad "phantom --kind list" "$(head -3 out.txt)"
expect_ok "phantom --kind nan_inf_f32" "$bin/wvol" phantom --kind nan_inf_f32 -o naninf.nrrd -q
expect_ok "lossy encode of NaN/Inf phantom" "$bin/wvol-encode" naninf.nrrd -o naninf.wvol --keep 5 -q
expect_ok "decode of NaN/Inf phantom" "$bin/wvol-decode" naninf.wvol -o naninf_back.nrrd -q
expect_fail "phantom --kind unknown" 1 "bogus: no such phantom kind" "$bin/wvol" phantom --kind bogus -o x.nrrd

# ---- wvol render ----
expect_ok "render a .wvol to PNG" "$bin/wvol" render k7.wvol -o r.png --size 64x96 --tile 16 -T 2
[[ -s r.png ]] && head -c 8 r.png | od -An -tx1 | grep -q "89 50 4e 47" && ok "render writes a PNG" || bad "render writes a PNG"
expect_ok "render the original to EXR" "$bin/wvol" render head.nrrd -o r.exr --size 64x96 --tf bone --method ray
[[ -s r.exr ]] && head -c 4 r.exr | od -An -tx1 | grep -q "76 2f 31 01" && ok "render writes an EXR" || bad "render writes an EXR"
expect_ok "render --json" "$bin/wvol" render k7.wvol -o r.png --size 64x96 -f --json
json_ok out.txt && grep -q '"samples"' out.txt && grep -q '"tiles_per_thread"' out.txt && ok "render --json parses" || bad "render --json" "$(head -c 300 out.txt)"
"$bin/wvol" info k7.wvol --lazy > out.txt && grep -q "not counted" out.txt && grep -q "^kept: " out.txt &&
  ! grep -q "^records:" out.txt && ok "info --lazy: the header's figures" || bad "info --lazy" "$(cat out.txt)"
"$bin/wvol" info k7.wvol --lazy --json > out.txt && json_ok out.txt && grep -q '"empty_blocks": null' out.txt &&
  ok "info --lazy --json" || bad "info --lazy --json" "$(head -c 300 out.txt)"
# --cache: opened lazily, with a cache smaller than one chunk: the same image and voxels.
"$bin/wvol" render k7.wvol -o lazy.png --size 64x96 --tile 16 -T 2 --cache 1 --json > out.txt && cmp -s r.png lazy.png &&
  grep -q '"evictions"' out.txt && ok "render --cache 1: the same image" || bad "render --cache 1: the same image" "$(cat out.txt)"
"$bin/wvol-decode" k7.wvol -o eager.nrrd -q && "$bin/wvol-decode" k7.wvol -o lazy.nrrd -q --cache 1 -T 2 &&
  cmp -s eager.nrrd lazy.nrrd && ok "decode --cache 1: the same voxels" || bad "decode --cache 1: the same voxels"
# A chunk damaged past the tables: a lazy open succeeds, the read that meets it fails.
cp k7.wvol lazybad.wvol && printf '\x5a' | dd of=lazybad.wvol bs=1 seek=$(( $(stat -c %s k7.wvol) - 3 )) conv=notrunc 2> /dev/null
expect_fail "decode --cache of a damaged chunk" 1 "lazybad.wvol: chunk [0-9]* checksum mismatch" "$bin/wvol-decode" lazybad.wvol -o lazybad.nrrd --cache 1M
[[ ! -e lazybad.nrrd ]] && ok "decode --cache of a damaged chunk leaves no output" || bad "decode --cache of a damaged chunk left an output"
expect_fail "render --cache of a damaged chunk" 1 "lazybad.wvol: chunk [0-9]* checksum mismatch" "$bin/wvol" render lazybad.wvol -o lazybad.png --size 64x96 --cache 1M
[[ ! -e lazybad.png ]] && ok "render --cache of a damaged chunk leaves no image" || bad "render --cache of a damaged chunk left an image"
expect_fail "render: bad --cache" 2 "" "$bin/wvol" render k7.wvol -o r3.png --cache lots
rm -f lazy.png eager.nrrd lazy.nrrd lazybad.wvol
expect_fail "render refuses an existing image" 1 "r.png: already exists" "$bin/wvol" render k7.wvol -o r.png --size 64x96
expect_fail "render: unknown transfer function" 1 "nosuch: is neither a preset" "$bin/wvol" render k7.wvol -o r2.png --tf nosuch
echo "not json" > bad_tf.json
expect_fail "render: unparsable transfer function file" 1 "bad_tf.json: " "$bin/wvol" render k7.wvol -o r2.png --tf bad_tf.json
expect_fail "render: bad --size" 2 "WIDTHxHEIGHT" "$bin/wvol" render k7.wvol -o r2.png --size 64
expect_fail "render: bad output extension" 1 "r2.jpg: output must end in .png or .exr" "$bin/wvol" render k7.wvol -o r2.jpg
expect_fail "render: truncated input" 1 "trunc.wvol: .*truncated" "$bin/wvol" render trunc.wvol -o r2.png
[[ ! -e r2.png ]] && ok "no image after failures" || bad "no image after failures"
no_temp_files "no temp files after render"
# -v echoes the camera exactly: given back by hand, it renders the same bytes.
expect_ok "render -v, an orthographic orbit" "$bin/wvol" render k7.wvol -o cam1.exr --exr-float --size 48x40 \
  --azimuth 33 --elevation 12 --ortho -v
eye=$(sed -n 's/.*camera eye \([^ ]*\) at .*/\1/p' err.txt)
at=$(sed -n 's/.* at \([^ ]*\) up .*/\1/p' err.txt)
up=$(sed -n 's/.* up \([^ ]*\), .*/\1/p' err.txt)
scale=$(sed -n 's/.*ortho half height \([^,]*\),.*/\1/p' err.txt)
expect_ok "render with the echoed camera" "$bin/wvol" render k7.wvol -o cam2.exr --exr-float --size 48x40 \
  --eye "$eye" --at "$at" --up "$up" --ortho --ortho-scale "$scale"
cmp -s cam1.exr cam2.exr && ok "the echoed camera renders the same image" || bad "echoed camera" "eye $eye at $at up $up scale $scale"
expect_fail "render: --ortho-scale needs --ortho" 2 "--ortho-scale needs --ortho" "$bin/wvol" render k7.wvol -o r2.png \
  --ortho-scale 10

# ---- wvol view ----
expect_fail "view: missing file" 1 "nope.wvol: cannot open" "$bin/wvol" view nope.wvol --no-browser
expect_fail "view: truncated file" 1 "trunc.wvol: .*truncated" "$bin/wvol" view trunc.wvol --no-browser
expect_fail "view: bad address" 1 "'nowhere' is not an IP address" "$bin/wvol" view k7.wvol --listen nowhere --no-browser
"$bin/wvol" view k7.wvol --port 0 --no-browser > view.out 2> view.err &
view_pid=$!
for _ in $(seq 100); do [[ -s view.out ]] && break; sleep 0.1; done
url=$(head -1 view.out | awk '{print $NF}')
port=${url#http://127.0.0.1:}; port=${port%%/*}; token=${url##*t=}
if [[ $(head -1 view.out) =~ ^wvol\ view:\ http://127\.0\.0\.1:[0-9]+/\?t=[0-9a-f]{64}$ ]]; then ok "view prints its URL"; else bad "view prints its URL" "$(cat view.out view.err)"; fi
http_get() {  # PATH TOKEN: the status line of GET PATH
  exec 3<>"/dev/tcp/127.0.0.1/$port"
  printf 'GET %s HTTP/1.1\r\nHost: 127.0.0.1:%s\r\nX-Wvol-Token: %s\r\nConnection: close\r\n\r\n' "$1" "$port" "$2" >&3
  head -1 <&3 | tr -d '\r'
  exec 3<&-
}
[[ $(http_get /api/volumes "$token") == "HTTP/1.1 200 OK" ]] && ok "view answers with the token" || bad "view answers with the token"
[[ $(http_get /api/volumes "wrong") == "HTTP/1.1 403 Forbidden" ]] && ok "view refuses a wrong token" || bad "view refuses a wrong token"
kill -TERM $view_pid
wait $view_pid && ok "view exits 0 on SIGTERM" || bad "view exits 0 on SIGTERM" "$(cat view.err)"

# ---- pinned outputs ----
"$bin/wvol" --help > help.txt
if diff -u "$here/expected/wvol-help.txt" help.txt > diff.txt; then ok "wvol --help is pinned"; else bad "wvol --help is pinned" "$(head -20 diff.txt)"; fi

finish
