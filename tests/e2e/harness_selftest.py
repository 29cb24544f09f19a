#!/usr/bin/env python3
"""The viewer test's own harness, without the viewer: the PNG decoder on every filter and
colour type, the DevTools client on a local page, and viewer_e2e.py against
mock_viewer.py (a stand-in server that keeps the contract), once as it is (must pass) and
with faults (each must fail, naming what broke).

Usage: harness_selftest.py WVOL. Exit 0 pass, 1 failure, 77 when Chromium is missing or
will not start headless.
"""
import base64
import concurrent.futures
import os
import random
import shlex
import struct
import subprocess
import sys
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
sys.dont_write_bytecode = True   # no __pycache__ in the source tree
sys.path.insert(0, HERE)

try:
    import numpy as np
except ImportError:
    print("browser harness: skipped: numpy is missing (run with Debian's /usr/bin/python3)")
    sys.exit(77)

import cdp  # noqa: E402
import png  # noqa: E402

failures = []


def check(ok, what):
    print(f"  {'ok  ' if ok else 'FAIL'} {what}", flush=True)
    if not ok:
        failures.append(what)


def paeth(a, b, c):
    p = a + b - c
    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
    return a if pa <= pb and pa <= pc else (b if pb <= pc else c)


def encode_filtered(img, depth, rng):
    """A PNG of img (h, w, channels) whose rows use filters 0-4 at random: a reference
    encoder, byte by byte, for decode() to be checked against."""
    h, w, ch = img.shape
    bpp = ch * depth // 8
    data = img.astype(">u2" if depth == 16 else np.uint8).tobytes()
    stride = w * bpp
    out = bytearray()
    prev = bytes(stride)
    for y in range(h):
        row = data[y * stride:(y + 1) * stride]
        kind = rng.randrange(5)
        out.append(kind)
        for x in range(stride):
            a = row[x - bpp] if x >= bpp else 0
            b = prev[x]
            c = prev[x - bpp] if x >= bpp else 0
            pred = (0, a, b, (a + b) // 2, paeth(a, b, c))[kind]
            out.append((row[x] - pred) & 0xFF)
        prev = row

    def chunk(k, body):
        return struct.pack(">I", len(body)) + k + body + struct.pack(">I", zlib.crc32(k + body))

    color = {1: 0, 2: 4, 3: 2, 4: 6}[ch]
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, depth, color, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(bytes(out))) + chunk(b"IEND", b""))


def png_checks():
    rng = random.Random(1)
    nrng = np.random.default_rng(1)
    bad = []
    for ch in (1, 2, 3, 4):
        for depth in (8, 16):
            for h, w in ((1, 1), (7, 13), (40, 31), (13, 60)):
                img = nrng.integers(0, 256 if depth == 8 else 65536, (h, w, ch))
                img[: h // 2] = (np.arange(w)[None, :, None] * 5) % 256   # smooth rows too
                got = png.decode(encode_filtered(img, depth, rng))
                ref = (img >> 8 if depth == 16 else img).astype(np.uint8)
                want = np.empty((h, w, 4), np.uint8)
                want[..., :3] = ref[..., :1] if ch <= 2 else ref[..., :3]
                want[..., 3] = ref[..., ch - 1] if ch in (2, 4) else 255
                if not np.array_equal(got, want):
                    bad.append(f"{ch} channels, {depth} bit, {w}x{h}")
    check(not bad, f"png.decode on filters 0-4, 1-4 channels, 8 and 16 bit{': ' + ', '.join(bad) if bad else ''}")
    img = nrng.integers(0, 256, (9, 11, 4)).astype(np.uint8)
    check(np.array_equal(png.decode(png.encode(img)), img), "png.encode round trip")
    a = np.zeros((2, 2, 4), np.uint8)
    b = a.copy()
    b[0, 0] = (255, 255, 255, 0)   # differs only where it is fully transparent
    check(png.psnr(a, b) == float("inf"), "psnr composites over black (transparent colour ignored)")


def browser_checks():
    try:
        browser = cdp.Browser.launch(timeout=45)
    except cdp.LaunchError as e:
        print(f"browser harness: skipped: headless chromium does not start: {e}")
        sys.exit(77)
    with browser:
        page = browser.new_page(1400, 1000)
        check(page.evaluate("innerWidth + 'x' + innerHeight + '@' + devicePixelRatio") == "1400x1000@1",
              "viewport 1400x1000 at device scale factor 1")
        page.navigate("data:text/html,<canvas id=c width=300 height=200 style='position:absolute;"
                      "left:50px;top:40px'></canvas>")
        page.evaluate("""(() => { const g = document.getElementById('c').getContext('2d');
            for (let i = 0; i < 300; i++) { g.fillStyle = `rgba(${i % 256},${i * 7 % 256},${i * 13 % 256},${i % 100 / 100})`;
              g.fillRect(i, 0, 1, 200 - i / 2); }
            window.got = [];
            for (const k of ['pointerdown', 'pointermove', 'pointerup', 'wheel', 'contextmenu'])
              document.getElementById('c').addEventListener(k, e => got.push([k, e.clientX, e.clientY, e.buttons, e.button]));
        })()""")
        shown = png.decode_data_url(page.evaluate("document.getElementById('c').toDataURL('image/png')"))
        pixels = page.evaluate("""(() => { const d = document.getElementById('c').getContext('2d')
            .getImageData(0, 0, 300, 200).data; let s = '';
            for (let i = 0; i < d.length; i += 8192) s += String.fromCharCode.apply(null, d.subarray(i, i + 8192));
            return btoa(s); })()""")
        want = np.frombuffer(base64.b64decode(pixels), np.uint8).reshape(200, 300, 4)
        check(np.array_equal(shown, want), "canvas.toDataURL decoded equals getImageData")
        check(page.element_center("#c") == (200, 140), "element_center")
        page.drag((100, 100), (200, 150), steps=5, interval=0.005)
        page.drag((150, 120), (160, 120), steps=2, interval=0.005, button="right")
        page.wheel(120, 90, delta_y=100)
        got = page.wait_for("got.some(e => e[0] === 'wheel') && got", timeout=5)
        kinds = [g[0] for g in got]
        down = kinds.index("pointerdown") if "pointerdown" in kinds else 0   # after a hover move
        drag = got[down:down + 7]
        check([g[0] for g in drag] == ["pointerdown"] + ["pointermove"] * 5 + ["pointerup"]
              and drag[0][1:3] == [100, 100] and drag[5][1:4] == [200, 150, 1],
              f"left drag arrives as pointer events ({kinds[:8]})")
        check(any(g[0] == "pointerdown" and g[4] == 2 for g in got), "right drag presses button 2")
        check(["wheel", 120, 90] == [g for g in got if g[0] == "wheel"][0][:3], "wheel at its point")
        check(png.decode(page.screenshot()).shape[:2] == (1000, 1400), "full-page screenshot 1400x1000")
        try:
            page.evaluate("null.x")
            check(False, "a throwing evaluate raises JSError")
        except cdp.JSError:
            check(True, "a throwing evaluate raises JSError")
        try:
            page.wait_for("false", timeout=0.3)
            check(False, "wait_for times out")
        except cdp.CDPError:
            check(True, "wait_for times out")
    check(browser.proc.poll() is not None, "close() ends the browser")


def mock_run(wvol, fault):
    e2e = os.path.join(HERE, "viewer_e2e.py")
    mock = os.path.join(HERE, "mock_viewer.py")
    server = [sys.executable, mock, *(["--fault", fault] if fault else []), wvol]
    r = subprocess.run([sys.executable, e2e, wvol, "--phantom-size", "64", "--size", "384",
                        "--server-cmd", shlex.join(server), "--timeout", "150"],
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=200)
    return r.returncode, r.stdout.decode("utf-8", "replace")


def mock_runs(wvol):
    # Two at a time: each run waits on its browser and server more than it computes, and
    # ctest gives this test both cores (20 s one after another, 13 s in pairs).
    cases = ((None, None), ("psnr", "PSNR"), ("orbit", "orbiting"),
             ("blank-slice", "#slice-sagittal is blank"), ("exit", "exited 3 on SIGINT"))
    with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(lambda case: mock_run(wvol, case[0]), cases))
    for (fault, expect), (returncode, out) in zip(cases, results):
        if fault is None:
            check(returncode == 0, "viewer_e2e.py passes against the mock viewer")
        else:
            check(returncode == 1 and expect in out, f"viewer_e2e.py fails on the mock's '{fault}' fault")
        if (returncode == 0) != (fault is None) or (fault and expect not in out):
            print("    " + out.strip().replace("\n", "\n    "))


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    if not cdp.find_chromium():
        print("browser harness: skipped: no chromium on PATH")
        return 77
    png_checks()
    browser_checks()
    mock_runs(sys.argv[1])
    print("browser harness: " + ("passed" if not failures else f"FAIL: {len(failures)} checks"))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
