#!/usr/bin/env bash
# Scene-aware encoding from the command line: wvol-encode --scene, wvol info showing it.
# Usage: scene_test.sh BIN_DIR
set -uo pipefail
bin=$(cd "$1" && pwd)
here=$(cd "$(dirname "$0")" && pwd)
source "$here/lib.sh"

# In HU: a ball of soft tissue (40) with a bone core (700) in one corner of air (-1000),
# so a skin and bone scene hides the air far from it.
python3 - <<'PY'
import struct
n = 96
vox = bytearray()
for z in range(64):
    for y in range(n):
        row = []
        for x in range(n):
            r2 = (x - 30) ** 2 + (y - 30) ** 2 + (z - 30) ** 2
            v = 700 if r2 < 64 else 40 if r2 < 400 else -1000
            row.append(v + (x * 7 + y * 13 + z * 5) % 11 - 5)
        vox += struct.pack("<%dh" % n, *row)
with open("head.nrrd", "wb") as f:
    f.write(b"NRRD0004\ntype: short\ndimension: 3\nsizes: 96 96 64\nendian: little\nencoding: raw\n\n" + bytes(vox))
PY
[[ -s head.nrrd ]] && ok "test volume" || bad "test volume"
expect_ok "plain encode" "$bin/wvol-encode" head.nrrd -o plain.wvol --keep 7 -q
expect_ok "scene encode" "$bin/wvol-encode" head.nrrd -o scene.wvol --keep 7 --scene skin --scene bone
[[ $(wc -l < err.txt) -eq 1 ]] && grep -qE "scene skin, bone: [1-9][0-9]* hidden blocks, [0-9]+ details dropped" err.txt &&
  ok "summary line names the scene, hidden blocks and dropped details" || bad "summary line" "$(cat err.txt)"
# The scene's description (the opacity points) takes about 2.5 KB of header.
[[ $(stat -c %s scene.wvol) -le $(( $(stat -c %s plain.wvol) + 3000 )) ]] && ok "scene file is no larger but for its header" ||
  bad "scene file size" "$(stat -c %s plain.wvol scene.wvol)"
expect_ok "scene encode --json" "$bin/wvol-encode" head.nrrd -o scene2.wvol --keep 7 --scene skin --scene bone --json -q
grep -qE '"hidden_blocks":[1-9]' out.txt && grep -qE '"dropped_details":[1-9]' out.txt &&
  grep -q '"transfer_functions":\["skin","bone"\]' out.txt && grep -qE '"visible":\[\[-800(\.0)?,"inf"\]\]' out.txt &&
  ok "encode --json has the scene" || bad "encode --json has the scene" "$(head -c 600 out.txt)"
cmp -s scene.wvol scene2.wvol && ok "same file with --json" || bad "same file with --json"

expect_ok "info of a scene file" "$bin/wvol" info scene.wvol
grep -qF "format:      wvol 3.2" out.txt && ok "info shows format 3.2" || bad "info shows format 3.2" "$(head -3 out.txt)"
grep -qE "^scene:       skin, bone; visible values \[-800, inf\]; [0-9]+ blocks hidden" out.txt &&
  ok "info shows the scene" || bad "info shows the scene" "$(cat out.txt)"
expect_ok "info --json of a scene file" "$bin/wvol" info scene.wvol --json
grep -q '"transfer_functions": \[' out.txt && grep -q '"skin"' out.txt && grep -q '"hidden_blocks"' out.txt &&
  ok "info --json shows the scene" || bad "info --json shows the scene" "$(grep -A12 scene out.txt)"
expect_ok "info of a plain file" "$bin/wvol" info plain.wvol
! grep -q "^scene:" out.txt && ok "no scene line without a scene" || bad "no scene line without a scene"
expect_ok "check a scene file" "$bin/wvol" check scene.wvol
expect_ok "decode a scene file" "$bin/wvol-decode" scene.wvol -o back.nrrd -q

# A ParaView JSON file works like a preset.
cat > tf.json <<'JSON'
[{"Name": "dense", "ColorSpace": "RGB", "RGBPoints": [0, 1, 1, 1, 2000, 1, 1, 1],
  "Points": [500, 0, 0.5, 0, 1500, 1, 0.5, 0]}]
JSON
expect_ok "scene from a file" "$bin/wvol-encode" head.nrrd -o file.wvol --keep 7 --scene tf.json --scene-spend -q
expect_ok "info of a file scene" "$bin/wvol" info file.wvol
grep -qE "^scene:       dense; visible values \[500, inf\]" out.txt && ok "file scene named and bounded" || bad "file scene" "$(grep scene out.txt)"

# Rendering: the scene's own function renders silently; one that shows what the scene
# dropped prints one warning line. Bone shows -16 HU and up, so a bone scene hides only the
# air, which an "air" function (lungs, -1000 HU) shows.
cat > air.json <<'JSON'
[{"Name": "air", "ColorSpace": "RGB", "RGBPoints": [-1100, 0.6, 0.8, 1, 0, 0.6, 0.8, 1],
  "Points": [-1100, 0, 0.5, 0, -1000, 0.3, 0.5, 0, -900, 0, 0.5, 0]}]
JSON
expect_ok "bone-only scene encode" "$bin/wvol-encode" head.nrrd -o bone.wvol --keep 7 --scene bone -q
expect_ok "render with the scene's function" "$bin/wvol" render bone.wvol -o bone.png --tf bone --size 64x64
! grep -q "warning" err.txt && ok "no warning for the scene's own function" || bad "no warning for the scene's own function" "$(cat err.txt)"
expect_ok "render with a foreign function" "$bin/wvol" render bone.wvol -o skin.png --tf air.json --size 64x64
[[ $(grep -c "warning: transfer function 'air' shows values" err.txt) -eq 1 ]] && grep -q "encoded for the scene bone" err.txt &&
  ok "warning for a foreign function" || bad "warning for a foreign function" "$(cat err.txt)"
[[ -s skin.png ]] && ok "the image is still written" || bad "the image is still written"
expect_ok "plain file renders silently with air" "$bin/wvol" render plain.wvol -o plain.png --tf air.json --size 64x64
! grep -q "warning" err.txt && ok "no warning without a scene" || bad "no warning without a scene" "$(cat err.txt)"

# Usage errors: exit 2, one line.
"$bin/wvol-encode" head.nrrd -o x.wvol --lossless --scene skin > out.txt 2> err.txt
rc=$?
[[ $rc -eq 2 ]] && grep -q "a scene drops details, so it needs a lossy encode" err.txt && [[ ! -e x.wvol ]] &&
  ok "--scene with --lossless is a usage error" || bad "--scene with --lossless" "exit $rc: $(cat err.txt)"
"$bin/wvol-encode" head.nrrd -o x.wvol --scene-spend > out.txt 2> err.txt
[[ $? -eq 2 ]] && ok "--scene-spend without --scene is a usage error" || bad "--scene-spend without --scene" "$(cat err.txt)"
"$bin/wvol-encode" head.nrrd -o x.wvol --scene nosuch > out.txt 2> err.txt
rc=$?
[[ $rc -eq 1 && $(wc -l < err.txt) -eq 1 ]] && grep -q "nosuch: is neither a preset" err.txt && [[ ! -e x.wvol ]] &&
  ok "unknown scene transfer function" || bad "unknown scene transfer function" "exit $rc: $(cat err.txt)"

finish
