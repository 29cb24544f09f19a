#!/usr/bin/env bash
# A memory limit (ulimit -v): a decode that cannot fit fails with one line naming the
# file and leaves no output; one that fits decodes exactly. Skipped (exit 77) where the
# tools cannot start under an address-space limit at all (sanitizer builds).
# Usage: memory_limit_test.sh BIN_DIR
set -uo pipefail
bin=$(cd "$1" && pwd)
here=$(cd "$(dirname "$0")" && pwd)
source "$here/lib.sh"

(ulimit -v 400000; "$bin/wvol-decode" --help > /dev/null 2>&1) ||
  skip_all "the tools cannot start under a 400 MB address-space limit here (a sanitizer build?)"
"$bin/wvol" phantom -o p256.nrrd --size 256 -q
"$bin/wvol-encode" p256.nrrd -o p256.wvol -q
"$bin/wvol-decode" p256.wvol -o p256.raw -q
refused=0 fitted=0 wrong=""
for kb in 40000 50000 60000 80000 120000 400000; do
  rm -f lim.raw
  (ulimit -v $kb; "$bin/wvol-decode" p256.wvol -o lim.raw -q) 2> err.txt
  rc=$?
  if [[ $rc -eq 0 ]]; then
    cmp -s lim.raw p256.raw && fitted=$((fitted + 1)) || wrong="$wrong $kb:output-differs"
  elif [[ $rc -eq 1 && $(wc -l < err.txt) -eq 1 ]] && grep -q "^wvol-decode: p256.wvol: .*memory" err.txt && [[ ! -e lim.raw ]]; then
    refused=$((refused + 1))
  else
    wrong="$wrong $kb:exit-$rc:$(head -c 200 err.txt)"
  fi
done
[[ -z $wrong && $refused -ge 1 && $fitted -ge 1 ]] && ok "ulimit -v: $refused limits refused with one line and no output, $fitted decoded" || bad "ulimit -v decode" "refused $refused fitted $fitted:$wrong"
no_temp_files "no temporary after out-of-memory"
finish
