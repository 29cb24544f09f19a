#!/usr/bin/env bash
# Distributed rendering under mpiexec: images identical to the threaded render for 1, 2 and
# 4 ranks (and ranks x threads, and both replication modes), and a failure on one rank
# ends every rank with one message instead of a hang.
# Usage: tests/mpi_test.sh BIN_DIR MPIEXEC
set -uo pipefail
bin=$1
mpiexec=$2
wvol=$bin/wvol
# Root in CI containers, and more ranks than this machine's cores.
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export OMPI_MCA_rmaps_base_oversubscribe=1
# Single-node runs: no network probing, no warnings about missing fabrics.
export OMPI_MCA_btl=self,vader OMPI_MCA_btl_base_warn_component_unused=0

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fails=0
pass() { echo "ok   $1"; }
fail() { echo "FAIL $1"; fails=$((fails + 1)); }
run_mpi() { timeout 120 "$mpiexec" -n "$@"; }

"$wvol" phantom -o "$work/head.nhdr" --size 64 -q || { echo "cannot write the phantom"; exit 1; }
"$wvol" encode "$work/head.nhdr" -o "$work/head.wvol" --keep 7 >/dev/null || { echo "cannot encode the phantom"; exit 1; }

for tf in skin bone; do
  "$wvol" render "$work/head.wvol" --tf "$tf" --size 160x200 --tile 16 -T 1 -o "$work/ref-$tf.exr" --exr-float >/dev/null \
    || fail "threaded render ($tf)"
  for spec in "1 1 broadcast" "2 1 broadcast" "4 1 broadcast" "2 2 read" "4 1 read"; do
    set -- $spec
    out="$work/mpi-$tf-$1x$2-$3.exr"
    if run_mpi "$1" "$wvol" render "$work/head.wvol" --tf "$tf" --size 160x200 --tile 16 -T "$2" --replicate "$3" \
         -o "$out" --exr-float >/dev/null 2>"$work/err" && cmp -s "$work/ref-$tf.exr" "$out"; then
      pass "$tf: $1 ranks x $2 threads ($3) gives the threaded image bit for bit"
    else
      fail "$tf: $1 ranks x $2 threads ($3)"; cat "$work/err"
    fi
  done
done

# Levels of detail: every rank plans the same levels, so mixed levels stay seamless across
# ranks too (a close camera and a budget that put the far blocks at level 2, the near at 0).
lodcam="--eye 31.5,-10,31.5 --at 31.5,31.5,31.5 --up 0,0,1 --fov 60"
"$wvol" render "$work/head.wvol" --tf bone --size 96x96 --tile 16 -T 1 --lod auto --lod-error 6 $lodcam -o "$work/lod-ref.exr" \
  --exr-float >/dev/null || fail "threaded render with --lod auto"
if run_mpi 2 "$wvol" render "$work/head.wvol" --tf bone --size 96x96 --tile 16 -T 1 --lod auto --lod-error 6 $lodcam \
     -o "$work/lod-mpi.exr" --exr-float >/dev/null 2>"$work/err" && cmp -s "$work/lod-ref.exr" "$work/lod-mpi.exr"; then
  pass "--lod auto: 2 ranks give the threaded image bit for bit"
else
  fail "--lod auto on 2 ranks"; cat "$work/err"
fi

# Per-rank statistics: every rank is listed, with its tiles adding up to the image's.
json=$(run_mpi 2 "$wvol" render "$work/head.wvol" --size 160x200 --tile 16 -T 1 -o "$work/j.png" --json 2>/dev/null)
if /usr/bin/python3 -c '
import json, sys
j = json.loads(sys.argv[1])
assert j["ranks"] == 2 and len(j["rank_tiles"]) == 2 and len(j["rank_comm_ratio"]) == 2
assert sum(j["rank_tiles"]) == j["tiles"] == 10 * 13, j
' "$json"; then pass "--json lists tiles, render and communication time per rank"; else fail "--json per rank: $json"; fi

# A file only rank 0 can read (read mode): every rank stops, one message, exit 1.
mkdir -p "$work/only0"
cp "$work/head.wvol" "$work/only0/x.wvol"
cat > "$work/rank_view.sh" <<EOF
#!/usr/bin/env bash
# Rank 1 sees a path that does not exist.
in="$work/only0/x.wvol"
[[ \${OMPI_COMM_WORLD_RANK:-0} == 1 ]] && in="$work/only0/missing.wvol"
exec "$wvol" render "\$in" --replicate read --size 64x64 -o "$work/never.png"
EOF
chmod +x "$work/rank_view.sh"
start=$(date +%s)
run_mpi 2 "$work/rank_view.sh" >/dev/null 2>"$work/err"; rc=$?
took=$(( $(date +%s) - start ))
msgs=$(grep -c "wvol render" "$work/err")
if [[ $rc -ne 0 && $rc -ne 124 && $msgs -eq 1 && ! -e "$work/never.png" ]] && grep -q "missing.wvol.*(rank 1)" "$work/err"; then
  pass "one rank failing to open ends every rank (rc $rc, ${took}s, one message)"
else
  fail "error path: rc $rc, $msgs messages, ${took}s"; cat "$work/err"
fi

# A missing file under broadcast: rank 0 fails, everyone stops.
run_mpi 4 "$wvol" render "$work/nope.wvol" -o "$work/never.png" >/dev/null 2>"$work/err"; rc=$?
msgs=$(grep -c "wvol render" "$work/err")
if [[ $rc -ne 0 && $rc -ne 124 && $msgs -eq 1 ]]; then pass "missing file under broadcast: one message, all ranks end"
else fail "missing file under broadcast: rc $rc, $msgs messages"; cat "$work/err"; fi

# A bad flag: every rank refuses it, rank 0 alone says so.
run_mpi 2 "$wvol" render "$work/head.wvol" --tile 7 -o "$work/never.png" >/dev/null 2>"$work/err"; rc=$?
msgs=$(grep -c -i "tile" "$work/err")
if [[ $rc -eq 2 && $msgs -ge 1 && $msgs -le 2 ]]; then pass "bad flag: exit 2 on every rank, rank 0 reports"
else fail "bad flag: rc $rc"; cat "$work/err"; fi

# An existing output without -f: refused before anything renders.
touch "$work/exists.png"
run_mpi 2 "$wvol" render "$work/head.wvol" -o "$work/exists.png" >/dev/null 2>"$work/err"; rc=$?
if [[ $rc -eq 1 && $(grep -c "already exists" "$work/err") -eq 1 && ! -s "$work/exists.png" ]]; then
  pass "existing output without -f: refused once"
else fail "existing output: rc $rc"; cat "$work/err"; fi

# Encoding over ranks: the one-process file, byte for byte, on 1, 2 and 4 ranks (lossy,
# lossless, bounded; gzip NRRD input; 37 slices, so the last rank's share is short).
"$wvol" phantom -o "$work/deep.nrrd" --size 40x48x37 -q
{ printf 'NRRD0004\ntype: short\ndimension: 3\nsizes: 64 64 64\nendian: little\nencoding: gzip\ndata file: head.raw.gz\n'; } > "$work/headgz.nhdr"
gzip -c "$work/head.raw" > "$work/head.raw.gz"
for in in head.nhdr headgz.nhdr deep.nrrd; do
  for mode in "--keep 7" "--lossless" "--keep 3 --max-error 30"; do
    "$wvol" encode "$work/$in" -o "$work/one.wvol" -f -q $mode || fail "one-process encode $in $mode"
    for n in 1 2 4; do
      if run_mpi "$n" "$wvol" encode "$work/$in" -o "$work/ranks.wvol" -f -q -T 1 $mode 2>"$work/err" &&
         cmp -s "$work/one.wvol" "$work/ranks.wvol"; then
        pass "encode $in $mode on $n ranks: the one-process file"
      else
        fail "encode $in $mode on $n ranks"; cat "$work/err"
      fi
    done
  done
done
# A scene: the blocks' ranges are joined over the ranks before any is hidden.
"$wvol" encode "$work/head.nhdr" -o "$work/one.wvol" -f -q --keep 5 --scene skin --scene-spend || fail "one-process scene encode"
for n in 2 4; do
  if run_mpi "$n" "$wvol" encode "$work/head.nhdr" -o "$work/ranks.wvol" -f -q -T 1 --keep 5 --scene skin --scene-spend \
       2>"$work/err" && cmp -s "$work/one.wvol" "$work/ranks.wvol"; then
    pass "encode with a scene on $n ranks: the one-process file"
  else
    fail "encode with a scene on $n ranks"; cat "$work/err"
  fi
done
run_mpi 2 "$wvol" encode "$work/head.nhdr" -o "$work/x.wvol" --rmse 3 >/dev/null 2>"$work/err"; rc=$?
if [[ $rc -eq 2 && $(grep -c "need the whole volume" "$work/err") -eq 1 ]]; then pass "encode over ranks refuses a target, once"
else fail "encode over ranks with a target: rc $rc"; cat "$work/err"; fi
# A slab one rank cannot read: the job ends with that rank's message, no output, no temporary.
head -c $(( $(stat -c %s "$work/head.raw.gz") / 2 )) "$work/head.raw.gz" > "$work/cut.raw.gz"
sed 's/head.raw.gz/cut.raw.gz/' "$work/headgz.nhdr" > "$work/cut.nhdr"
run_mpi 2 "$wvol" encode "$work/cut.nhdr" -o "$work/cut.wvol" --keep 7 >/dev/null 2>"$work/err"; rc=$?
if [[ $rc -ne 0 && $rc -ne 124 && ! -e "$work/cut.wvol" ]] && grep -q "cut.nhdr: .*gzip" "$work/err" &&
   ! ls -a "$work" | grep -q '\.tmp\.'; then
  pass "a cut input ends the encode on every rank (rc $rc), no output"
else fail "cut input over ranks: rc $rc"; cat "$work/err"; ls -a "$work"; fi

echo "$fails failed"
[[ $fails -eq 0 ]]
