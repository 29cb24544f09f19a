# The harness the command-line tests share: sourced, after `bin` is set, by each
# tests/cli/*_test.sh. It makes a scratch folder and moves into it, counts results, and
# `finish` exits 0 (all passed), 1 (a failure) or 77 (skipped: nothing could be tested).
work=$(mktemp -d /tmp/wvol-cli.XXXXXX)
trap 'rm -rf "$work"' EXIT
cd "$work" || exit 1
pass=0 fail=0

ok() { pass=$((pass + 1)); echo "ok - $1"; }
bad() { fail=$((fail + 1)); echo "not ok - $1"; [[ -n ${2:-} ]] && echo "    $2"; }

# expect_fail NAME EXIT_CODE PATTERN CMD...: the command exits with EXIT_CODE and prints
# exactly one stderr line matching PATTERN.
expect_fail() {
  local name=$1 code=$2 pattern=$3
  shift 3
  "$@" > out.txt 2> err.txt
  local rc=$?
  local lines
  lines=$(wc -l < err.txt)
  if [[ $rc -ne $code ]]; then bad "$name" "exit $rc, want $code: $(head -c 300 err.txt)"; return; fi
  if [[ $code -eq 1 && $lines -ne 1 ]]; then bad "$name" "want one line on stderr, got $lines: $(head -c 300 err.txt)"; return; fi
  if ! grep -qE -- "$pattern" err.txt; then bad "$name" "stderr does not match /$pattern/: $(head -c 300 err.txt)"; return; fi
  ok "$name"
}

# expect_ok NAME CMD...: the command exits 0; its stdout is in out.txt, its stderr in err.txt.
expect_ok() {
  local name=$1
  shift
  if "$@" > out.txt 2> err.txt; then ok "$name"; else bad "$name" "exit $?: $(head -c 300 err.txt)"; fi
}

no_temp_files() {
  if ls -a | grep -q '\.tmp\.'; then bad "$1" "stray temp files: $(ls -a | grep '\.tmp\.')"; else ok "$1"; fi
}

# skip_all WHY: nothing this script checks can run here.
skip_all() {
  echo "SKIPPED: $1"
  exit 77
}

finish() {
  echo "$pass passed, $fail failed"
  ((fail == 0 && pass > 0))
}
