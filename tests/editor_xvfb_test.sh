#!/bin/bash
# The interactive editor for real, under Xvfb: start semm-editor on a synthetic map with a
# random-weights checkpoint (its own helper mode), save, draw a stroke with xdotool, save again,
# and check that the saved line map and displacement changed where the stroke went and nowhere
# far from it (the line map strictly; the displacement strictly only with a trained
# checkpoint in $SEMM_EDITOR_CHECKPOINT, since random weights move the global code as well).
# Skips (exit 0) when xvfb-run / Xvfb or xdotool are missing.
#   usage: editor_xvfb_test.sh <semm-editor binary> <work dir>
set -u
EDITOR=${1:?semm-editor binary}
WORK=${2:?work dir}
for tool in xvfb-run Xvfb xdotool python3; do
  if ! command -v "$tool" >/dev/null 2>&1; then
    echo "SKIPPED (editor under Xvfb): $tool is not installed (apt-get install xvfb xdotool)"
    exit 0
  fi
done
rm -rf "$WORK" && mkdir -p "$WORK/out" || exit 1
"$EDITOR" --make-test-checkpoint "$WORK/ckpt.safetensors" --make-test-map "$WORK/map.png" --seed 3 || exit 1
# a trained checkpoint (optional) makes the displacement-locality check strict
if [ -n "${SEMM_EDITOR_CHECKPOINT:-}" ]; then cp "$SEMM_EDITOR_CHECKPOINT" "$WORK/ckpt.safetensors" || exit 1; fi

cat > "$WORK/drive.sh" <<'EOF'
#!/bin/bash
# runs inside xvfb-run: drives the editor, then checks the saved files
set -u
EDITOR=$1; WORK=$2
"$EDITOR" "$WORK/map.png" --checkpoint "$WORK/ckpt.safetensors" --mask none --out "$WORK/out" \
  --ready-file "$WORK/ready" > "$WORK/editor.log" 2>&1 &
PID=$!
wait_for() { for _ in $(seq 1 ${2:-600}); do [ -e "$1" ] && return 0; kill -0 $PID 2>/dev/null || return 1; sleep 0.1; done; return 1; }
fail() { echo "FAIL: $*"; cat "$WORK/editor.log"; kill $PID 2>/dev/null; exit 1; }
wait_for "$WORK/ready" || fail "editor did not start"
WID=$(xdotool search --sync --name '^semm-editor$' | head -1)
[ -n "$WID" ] || fail "no editor window"
read RX RY RW RH < "$WORK/ready"   # the image's screen rectangle (cv::getWindowImageRect)
at() { echo $((RX + $1 * RW / 512)) $((RY + $2 * RH / 512)); }  # canvas (512^2) -> screen
xdotool windowfocus --sync "$WID" 2>/dev/null || true
xdotool mousemove $(at 256 256)
sleep 0.5
xdotool key s
wait_for "$WORK/out/dpmap_000.png" || fail "first save (key s) wrote nothing"
# a stroke from (120,380) to (380,380) in the 512 canvas = row 190, columns 60..190 of the map
xdotool mousemove $(at 120 380) mousedown 1
for x in $(seq 130 10 380); do xdotool mousemove $(at $x 380); sleep 0.02; done
xdotool mouseup 1
sleep 0.5
xdotool key s
wait_for "$WORK/out/dpmap_001.png" || fail "second save (key s) wrote nothing"
sleep 0.3
xdotool key q
wait $PID
exit 0
EOF
chmod +x "$WORK/drive.sh"
xvfb-run -a -s "-screen 0 1280x1024x24" "$WORK/drive.sh" "$EDITOR" "$WORK" || exit 1

python3 - "$WORK/out" <<'EOF' || exit 1
import sys, zlib, struct
def png(path):  # minimal PNG reader: 8-bit / 16-bit grayscale, no interlace
    d = open(path, 'rb').read(); i = 8; idat = b''; w = h = depth = 0
    while i < len(d):
        n, t = struct.unpack('>I4s', d[i:i+8]); c = d[i+8:i+8+n]; i += 12 + n
        if t == b'IHDR': w, h, depth, ctype = struct.unpack('>IIBB', c[:10]); assert ctype == 0, path
        if t == b'IDAT': idat += c
    raw = zlib.decompress(idat); bpp = depth // 8; stride = w * bpp; rows = []; prev = bytearray(stride); p = 0
    for _ in range(h):
        f = raw[p]; line = bytearray(raw[p+1:p+1+stride]); p += 1 + stride
        for x in range(stride):
            a = line[x-bpp] if x >= bpp else 0; b = prev[x]; cc = prev[x-bpp] if x >= bpp else 0
            if f == 1: line[x] = (line[x] + a) & 255
            elif f == 2: line[x] = (line[x] + b) & 255
            elif f == 3: line[x] = (line[x] + (a + b) // 2) & 255
            elif f == 4:
                pa, pb, pc = abs(b - cc), abs(a - cc), abs(a + b - 2 * cc)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else cc)) & 255
        rows.append([int.from_bytes(line[k*bpp:(k+1)*bpp], 'big') for k in range(w)]); prev = line
    return rows
out = sys.argv[1]
s0, s1 = png(out + '/seg_000.png'), png(out + '/seg_001.png')
d0, d1 = png(out + '/dpmap_000.png'), png(out + '/dpmap_001.png')
near = lambda r, c, m: 190 - m <= r <= 190 + m and 60 - m <= c <= 190 + m
seg_changed = [(r, c) for r in range(256) for c in range(256) if s0[r][c] != s1[r][c]]
assert seg_changed, 'the line map did not change'
far = [p for p in seg_changed if not near(p[0], p[1], 4)]
assert not far, 'line map changed away from the stroke: %s' % far[:5]
assert all(s1[r][c] == 255 for r, c in seg_changed), 'the stroke must add lines'
dd = [[abs(d1[r][c] - d0[r][c]) for c in range(256)] for r in range(256)]
n_near = [dd[r][c] for r in range(256) for c in range(256) if near(r, c, 12)]
n_far = [dd[r][c] for r in range(256) for c in range(256) if not near(r, c, 64)]
m_near, m_far = sum(n_near) / len(n_near), sum(n_far) / max(1, len(n_far))
print('line pixels changed: %d; mean |change| of the displacement code near the stroke %.2f, far from it %.2f'
      % (len(seg_changed), m_near, m_far))
assert m_near > 0, 'the displacement did not change near the stroke'
# Random weights change the global code too, so the whole map moves a little; locality of the
# displacement change is a property of a trained model: checked with SEMM_EDITOR_CHECKPOINT.
import os
if os.environ.get('SEMM_EDITOR_CHECKPOINT'):
    assert m_near > 4 * m_far, 'the displacement changed as much far from the stroke as near it'
print('PASS')
EOF
