#!/usr/bin/env python3
"""End-to-end test of `wvol view` in a real headless Chromium, and its latency benchmark.

Usage:
  viewer_e2e.py WVOL                       ctest: a 96^3 phantom, loose sanity limits
  viewer_e2e.py WVOL --volume F [--keep K] any volume (encoded once into --cache) or .wvol
  viewer_e2e.py WVOL --volume F --bench    more orbits and slice steps per --tf, a markdown
                                           table of the latency figures against the targets
  viewer_e2e.py WVOL --screenshot DIR      DIR/viewer-3d.png after the flow (vhm_head
                                           from ../shared/data unless --volume says)

WVOL is the `wvol` binary (wvol-encode is looked for beside it). The flow: start
`wvol view FILE --port 0 --no-browser`, open its URL (&size=N) in a 1400x1000 page, wait for
window.wvolTest.idle(), pick a named view, orbit (left drag), zoom (wheel), pan (right drag),
switch the transfer function and the window/level preset, step the axial slice by wheel and
the coronal one by its slider; then the displayed still frame must match `wvol render` of
wvolTest.commandArgs() (PSNR >= 40 dB, both composited over black), the slices must not be
blank, every latency list must have entries, and the server must exit 0 on SIGINT (and a
second one on SIGTERM).

Exit status: 0 pass, 1 failure (each one printed), 77 skipped (no Chromium, a browser that
will not start headless, or a --volume that is absent), with a one-line reason.
"""
import argparse
import json
import os
import select
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
sys.dont_write_bytecode = True   # no __pycache__ in the source tree
sys.path.insert(0, HERE)

try:
    import numpy as np  # noqa: F401  (png needs it; a clear skip rather than a traceback)
except ImportError:
    print("viewer e2e: skipped: numpy is missing (run with Debian's /usr/bin/python3)")
    sys.exit(77)

import cdp  # noqa: E402
import png  # noqa: E402
from figures import bench_table, print_figures, sanity_failures, summary  # noqa: E402

SKIP = 77
PSNR_MIN = 40.0
TFS = ("skin", "bone", "muscle")
VIEWS = ("front", "back", "left", "right", "top", "bottom")
WLS = ("brain", "bone", "lung")
AXES = ("axial", "coronal", "sagittal")


class Failure(Exception):
    """A check that failed: the test goes on where it can and reports all of them."""


class Skip(Exception):
    pass


def log(msg):
    print(msg, flush=True)


# -- processes and the overall deadline -------------------------------------------------------

class Cleanup:
    """Everything started, ended in reverse order on exit, an exception, a signal or the
    overall deadline (a watchdog thread), so the test never hangs and leaves nothing behind."""

    def __init__(self, deadline_s):
        self.actions = []
        self.lock = threading.Lock()
        self.done = False
        self.deadline = time.monotonic() + deadline_s
        self.deadline_s = deadline_s
        self.expired = False
        self.watchdog = threading.Timer(deadline_s, self._expired)
        self.watchdog.daemon = True
        self.watchdog.start()

    def add(self, action):
        with self.lock:
            self.actions.append(action)

    def left(self):
        return max(0.0, self.deadline - time.monotonic())

    def run(self):
        with self.lock:
            if self.done:
                return
            self.done = True
            actions, self.actions = self.actions[::-1], []
        self.watchdog.cancel()
        for action in actions:
            try:
                action()
            except Exception as e:  # cleanup goes on whatever one step does
                log(f"viewer e2e: cleanup: {e}")

    def _expired(self):
        self.expired = True   # what fails in the main thread from here on is a consequence
        log(f"viewer e2e: FAIL: overall deadline of {self.deadline_s:g} s passed; stopping")
        self.run()
        os._exit(1)


def stop_process(proc, sig=signal.SIGTERM, wait=5.0):
    """Signal, wait, SIGKILL: the exit status, or None when it had to be killed."""
    if proc.poll() is not None:
        return proc.returncode
    try:
        proc.send_signal(sig)
        return proc.wait(wait)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(5)
        return None


def run_tool(argv, timeout, what):
    try:
        r = subprocess.run(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=timeout)
    except subprocess.TimeoutExpired:
        raise Failure(f"{what}: no exit within {timeout:g} s: {shlex.join(argv)}")
    if r.returncode != 0:
        out = r.stdout.decode("utf-8", "replace").strip()
        raise Failure(f"{what}: exit {r.returncode}: {shlex.join(argv)}\n    {out[-2000:]}")
    return r.stdout.decode("utf-8", "replace")


class Server:
    """`wvol view` (or --server-cmd): started, its URL read from the first stdout line."""

    def __init__(self, argv, cleanup, log_path):
        self.argv = argv
        self.log_path = log_path
        self.stderr = open(log_path, "wb")
        self.spawn_epoch_ms = time.time() * 1000.0   # just before the spawn: the first-frame clock
        self.proc = subprocess.Popen([*cdp.parent_death_prefix("TERM"), *argv], stdin=subprocess.DEVNULL,
                                     stdout=subprocess.PIPE, stderr=self.stderr, start_new_session=True)
        self.stopped = False
        cleanup.add(self.stop)
        SERVERS.append(self)
        self.first_line = None
        self.later_output = []

    def read_url(self, timeout):
        fd = self.proc.stdout.fileno()
        buf = b""
        end = time.monotonic() + timeout
        while b"\n" not in buf:
            left = end - time.monotonic()
            if left <= 0:
                raise Failure(f"`{shlex.join(self.argv)}` printed no first line within {timeout:g} s"
                              f"{self._stderr_tail()}")
            ready, _, _ = select.select([fd], [], [], min(left, 0.5))
            if ready:
                chunk = os.read(fd, 4096)
                if not chunk:
                    code = self.proc.wait(5)
                    raise Failure(f"`{shlex.join(self.argv)}` exited ({code}) before printing its URL"
                                  f"{self._stderr_tail()}")
                buf += chunk
        line, _, rest = buf.partition(b"\n")
        self.first_line = line.decode("utf-8", "replace").rstrip("\r")
        self.later_output.append(rest)
        threading.Thread(target=self._drain, daemon=True).start()
        if not self.first_line.startswith("wvol view: http://127.0.0.1:") or "?t=" not in self.first_line:
            raise Failure(f"first stdout line is {self.first_line!r}; the contract says "
                          "'wvol view: http://127.0.0.1:PORT/?t=TOKEN'")
        return self.first_line.split()[-1]

    def _drain(self):
        for chunk in iter(lambda: self.proc.stdout.read1(65536), b""):
            self.later_output.append(chunk)

    def _stderr_tail(self, n=15):
        try:
            with open(self.log_path, "rb") as f:
                lines = f.read().decode("utf-8", "replace").strip().splitlines()[-n:]
        except OSError:
            return ""
        return ("\n    stderr: " + "\n    stderr: ".join(lines)) if lines else ""

    def stop(self, sig=signal.SIGTERM):
        """SIGTERM or SIGINT; the contract says it exits 0. Returns that status (None when
        it had to be killed)."""
        if self.stopped:
            return self.proc.returncode
        self.stopped = True
        code = stop_process(self.proc, sig, 5.0)
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)   # anything it left in its group
        except (ProcessLookupError, PermissionError):
            pass
        self.stderr.close()
        return code


# -- the page ---------------------------------------------------------------------------------

class Viewer:
    """The viewer page, through window.wvolTest and synthetic input."""

    def __init__(self, page, cleanup, failures):
        self.page = page
        self.cleanup = cleanup
        self.failures = failures

    def js(self, expr, timeout=10.0):
        return self.page.evaluate(expr, timeout=min(timeout, max(1.0, self.cleanup.left())))

    def wait_idle(self, what, timeout=60.0):
        t = time.monotonic()
        self.page.wait_for("window.wvolTest && window.wvolTest.idle() === true",
                           timeout=min(timeout, self.cleanup.left()), interval=0.02,
                           what=f"wvolTest.idle() after {what}")
        return time.monotonic() - t

    def info(self):
        return self.js("window.wvolTest.frameInfo()")

    def frame(self):
        return png.decode_data_url(self.js("window.wvolTest.frameDataURL()", timeout=20))

    def canvas_image(self, selector):
        url = self.js(f"document.querySelector({json.dumps(selector)}).toDataURL('image/png')", 20)
        return png.decode_data_url(url)

    def center(self, selector):
        c = self.page.element_center(selector)
        if c is None:
            raise Failure(f"no element {selector}")
        return c

    def set_select(self, selector, value):
        """Sets a <select> the way a user does: value, then 'input' and 'change' events."""
        ok = self.js(f"""(() => {{
            const s = document.querySelector({json.dumps(selector)});
            if (!s || ![...s.options].some(o => o.value === {json.dumps(value)})) return false;
            s.value = {json.dumps(value)};
            s.dispatchEvent(new Event('input', {{bubbles: true}}));
            s.dispatchEvent(new Event('change', {{bubbles: true}}));
            return true;
        }})()""")
        if not ok:
            raise Failure(f"{selector} has no option {value!r}")

    def select_value(self, selector):
        return self.js(f"document.querySelector({json.dumps(selector)}).value")

    def options(self, selector):
        return self.js(f"""(() => {{ const s = document.querySelector({json.dumps(selector)});
            return s ? [...s.options].map(o => o.value) : null; }})()""")

    def slider(self, axis):
        v = self.js(f"(() => {{ const e = document.getElementById('slider-{axis}');"
                    "return e ? [Number(e.value), Number(e.min), Number(e.max)] : null; })()")
        if v is None:
            raise Failure(f"no #slider-{axis}")
        return v

    def orbit(self, dx, steps=20, interval=0.016):
        x, y = self.center("#view3d")
        self.page.drag((x - dx / 2, y), (x + dx / 2, y + dx / 8), steps=steps, interval=interval)

    def pan(self, dx, dy, steps=10):
        x, y = self.center("#view3d")
        self.page.drag((x, y), (x + dx, y + dy), steps=steps, button="right")

    def zoom(self, notches, delta=-100.0):
        x, y = self.center("#view3d")
        for _ in range(notches):
            self.page.wheel(x, y, delta_y=delta)
            time.sleep(0.016)


def check_contract(v, size):
    """Elements and hooks the contract names; returns the differences found."""
    diffs = []
    present = v.js("""(() => {
        const q = s => !!document.querySelector(s);
        return {view3d: q('canvas#view3d'), tf: q('select#tf'), view: q('select#view'),
                wl: q('select#wl'), axial: q('canvas#slice-axial'), coronal: q('canvas#slice-coronal'),
                sagittal: q('canvas#slice-sagittal'), sliderAxial: q('input#slider-axial'),
                sliderCoronal: q('input#slider-coronal'), sliderSagittal: q('input#slider-sagittal'),
                hooks: ['idle', 'reset', 'commandArgs', 'command', 'frameDataURL', 'frameInfo']
                    .filter(k => typeof (window.wvolTest || {})[k] !== 'function'),
                latency: window.wvolTest && window.wvolTest.latency ?
                    ['moving', 'still', 'slice'].filter(k => !Array.isArray(window.wvolTest.latency[k])) : 'missing'};
    })()""")
    for key, sel in (("view3d", "canvas#view3d"), ("tf", "select#tf"), ("view", "select#view"),
                     ("wl", "select#wl"), ("axial", "canvas#slice-axial"),
                     ("coronal", "canvas#slice-coronal"), ("sagittal", "canvas#slice-sagittal"),
                     ("sliderAxial", "input#slider-axial"), ("sliderCoronal", "input#slider-coronal"),
                     ("sliderSagittal", "input#slider-sagittal")):
        if not present[key]:
            diffs.append(f"no {sel}")
    if present["hooks"]:
        diffs.append(f"window.wvolTest lacks functions {present['hooks']}")
    if present["latency"]:
        diffs.append(f"wvolTest.latency lacks arrays {present['latency']}")
    for sel, want in (("select#tf", TFS), ("select#view", VIEWS), ("select#wl", WLS)):
        got = v.options(sel)
        if got is not None and not set(want) <= set(got):
            diffs.append(f"{sel} options {got}, the contract names {list(want)}")
    box = v.js("(() => { const c = document.querySelector('canvas#view3d'); if (!c) return null;"
               "const b = c.getBoundingClientRect(); return [b.width, b.height, c.width, c.height,"
               "devicePixelRatio]; })()")
    if box and (abs(box[0] - size) > 0.5 or abs(box[1] - size) > 0.5):
        diffs.append(f"canvas#view3d is {box[0]:g}x{box[1]:g} CSS px with &size={size}")
    return diffs


def blank_reason(img):
    """Why an RGBA image counts as blank (None when it is not): a single colour, or all
    transparent."""
    rgb = png.over_black(img)
    if img[..., 3].max() == 0:
        return "all transparent"
    if float(rgb.max() - rgb.min()) < 8:
        return f"flat (values {rgb.min():.0f}..{rgb.max():.0f})"
    return None


def differs(a, b):
    return a.shape != b.shape or bool(np.any(a != b))


# -- the flow ---------------------------------------------------------------------------------

def compare_with_render(v, args, tmp, label):
    """The displayed still frame against `wvol render` of commandArgs(); returns the PSNR."""
    info = v.info()
    if info.get("quality") != "still":
        raise Failure(f"{label}: frameInfo().quality is {info.get('quality')!r} while idle")
    shown = v.frame()
    cmd = v.js("window.wvolTest.commandArgs()")
    text = v.js("window.wvolTest.command()")
    if not isinstance(cmd, list) or not cmd or cmd[0] != "render":
        raise Failure(f"{label}: commandArgs() is {cmd!r}, not ['render', ...]")
    if not isinstance(text, str) or "render" not in text:
        raise Failure(f"{label}: command() is {text!r}")
    out = os.path.join(tmp, f"render-{label}.png")
    argv = list(cmd)
    if "-o" in argv:
        argv[argv.index("-o") + 1] = out
    elif "--output" in argv:
        argv[argv.index("--output") + 1] = out
    else:
        raise Failure(f"{label}: commandArgs() has no -o: {cmd}")
    argv = [args.wvol, *argv, "-f"]
    run_tool(argv, timeout=min(120, v.cleanup.left()), what=f"{label}: wvol render")
    with open(out, "rb") as f:
        rendered = png.decode(f.read())
    if (info.get("width"), info.get("height")) != (shown.shape[1], shown.shape[0]):
        raise Failure(f"{label}: frameInfo() says {info.get('width')}x{info.get('height')}, "
                      f"frameDataURL() is {shown.shape[1]}x{shown.shape[0]}")
    if rendered.shape != shown.shape:
        raise Failure(f"{label}: the displayed frame is {shown.shape[1]}x{shown.shape[0]}, "
                      f"`wvol render` wrote {rendered.shape[1]}x{rendered.shape[0]} ({shlex.join(argv)})")
    value = png.psnr(shown, rendered)
    log(f"  {label}: displayed still vs `{shlex.join(cmd)}`: PSNR {value:.2f} dB")
    if value < PSNR_MIN:
        with open(os.path.join(tmp, f"shown-{label}.png"), "wb") as f:
            f.write(png.encode(shown))
        where = (f"shown-{label}.png and render-{label}.png kept in {args.keep_failed}" if args.keep_failed
                 else "--keep-failed DIR keeps both images")
        raise Failure(f"{label}: displayed still and `wvol render` differ: PSNR {value:.2f} dB "
                      f"< {PSNR_MIN:g} ({where}; command {shlex.join(argv)})")
    return value


def step_slice_by_wheel(v, axis, failures, steps, delta=100.0):
    x, y = v.center(f"#slice-{axis}")
    for i in range(steps):
        before = v.slider(axis)[0]
        v.page.wheel(x, y, delta_y=delta)
        v.wait_idle(f"wheel over #slice-{axis}")
        after = v.slider(axis)[0]
        if abs(after - before) != 1:
            failures.append(f"one wheel event over #slice-{axis} moved #slider-{axis} from "
                            f"{before:g} to {after:g} (the contract: by one)")
            return


def step_slice_by_slider(v, axis):
    value, lo, hi = v.slider(axis)
    target = value + 1 if value + 1 <= hi else value - 1
    v.js(f"""(() => {{ const e = document.getElementById('slider-{axis}'); e.value = {target};
        e.dispatchEvent(new Event('input', {{bubbles: true}}));
        e.dispatchEvent(new Event('change', {{bubbles: true}})); }})()""")
    v.wait_idle(f"#slider-{axis} set to {target:g}")


def open_viewer(args, browser, cleanup, file, tmp, failures, run_label):
    """Server started, page opened, first frame and idle awaited: (viewer, server, first ms)."""
    page = browser.new_page(1400, 1000)
    argv = (shlex.split(args.server_cmd) if args.server_cmd else [args.wvol, "view"])
    argv = [*argv, file, "--port", "0", "--no-browser"]
    server = Server(argv, cleanup, os.path.join(tmp, f"view-{run_label}.log"))
    url = server.read_url(timeout=min(30, cleanup.left()))
    sep = "&" if "?" in url else "?"
    page.navigate(f"{url}{sep}size={args.size}", timeout=min(30, cleanup.left()))
    v = Viewer(page, cleanup, failures)
    first = v.page.wait_for("window.wvolTest && window.wvolTest.firstFrameEpochMs",
                            timeout=min(60, cleanup.left()), what="wvolTest.firstFrameEpochMs")
    first_ms = first - server.spawn_epoch_ms
    v.wait_idle("loading the page")
    return v, server, first_ms


def switch_to(v, selector, choices, prefer):
    """Selects prefer, or when it is already selected the next choice; returns the value."""
    current = v.select_value(selector)
    value = prefer if current != prefer else next(c for c in choices if c != current)
    v.set_select(selector, value)
    return value


def flow(args, browser, cleanup, file, tmp, failures, tf=None, run_label="test"):
    """The whole interaction on one server; returns the figures."""
    v, server, first_ms = open_viewer(args, browser, cleanup, file, tmp, failures, run_label)
    mark = browser.event_mark()
    diffs = check_contract(v, args.size)
    if diffs:
        raise Failure("the page does not match the contract:\n    " + "\n    ".join(diffs))
    frame0 = v.frame()
    if blank_reason(frame0):
        failures.append(f"the first still frame is blank ({blank_reason(frame0)})")
    log(f"  first frame {first_ms:.0f} ms after the spawn; frameInfo {json.dumps(v.info())}")

    if tf:  # bench: the transfer function under test before anything is timed
        if v.select_value("#tf") != tf:
            v.set_select("#tf", tf)
            v.wait_idle(f"#tf = {tf}")
    v.js("window.wvolTest.reset()")
    if any(v.js("window.wvolTest.latency")[k] for k in ("moving", "still", "slice")):
        failures.append("wvolTest.reset() left entries in wvolTest.latency")

    view = switch_to(v, "#view", VIEWS, "left")
    v.wait_idle(f"#view = {view}")
    frame1 = v.frame()
    if not differs(frame0, frame1):
        failures.append(f"selecting the {view} view left the 3D frame unchanged")

    orbits = args.orbits
    for i in range(orbits):
        v.orbit(200 if i % 2 == 0 else -160)
        v.wait_idle("an orbit")
    frame2 = v.frame()
    if not differs(frame1, frame2):
        failures.append("orbiting (left drag on #view3d) left the 3D frame unchanged")
    if v.info().get("quality") != "still":
        failures.append(f"after the orbit, idle() with frameInfo().quality {v.info().get('quality')!r}")

    if not tf:
        v.zoom(3)
        v.wait_idle("wheel zoom on #view3d")
        frame3 = v.frame()
        if not differs(frame2, frame3):
            failures.append("wheel over #view3d (zoom) left the 3D frame unchanged")
        v.pan(40, -25)
        v.wait_idle("right-drag pan on #view3d")
        if not differs(frame3, v.frame()):
            failures.append("right-drag on #view3d (pan) left the 3D frame unchanged")
        new_tf = switch_to(v, "#tf", TFS, "bone")
        v.wait_idle(f"#tf = {new_tf}")
        if v.info().get("tf") != new_tf:
            failures.append(f"#tf set to {new_tf}, frameInfo().tf is {v.info().get('tf')!r}")

        axial0 = v.canvas_image("#slice-axial")
        wl = switch_to(v, "#wl", WLS, "bone")
        v.wait_idle(f"#wl = {wl}")
        if not differs(axial0, v.canvas_image("#slice-axial")):
            failures.append(f"window/level {wl} left #slice-axial unchanged")

    for axis in AXES if tf else ("axial",):
        step_slice_by_wheel(v, axis, failures, args.slice_steps)
    if not tf:
        step_slice_by_slider(v, "coronal")

    psnr = compare_with_render(v, args, tmp, run_label)
    for axis in AXES:
        why = blank_reason(v.canvas_image(f"#slice-{axis}"))
        if why:
            failures.append(f"#slice-{axis} is blank ({why})")
    latency = v.js("window.wvolTest.latency")
    for key in ("moving", "still", "slice"):
        values = latency.get(key) or []
        if not values:
            failures.append(f"wvolTest.latency.{key} is empty after the flow")
        elif not all(isinstance(x, (int, float)) and x >= 0 for x in values):
            failures.append(f"wvolTest.latency.{key} holds non-numbers or negatives: {values[:10]}")
    thrown = {}
    for e in v.page.events("Runtime.exceptionThrown"):
        d = e.get("exceptionDetails", {})
        text = (d.get("exception", {}).get("description") or d.get("text", "?")).splitlines()[0]
        thrown[text] = thrown.get(text, 0) + 1
    for text, count in thrown.items():
        failures.append(f"page exception{f' (x{count})' if count > 1 else ''}: {text}")
    for e in v.page.events("Runtime.consoleAPICalled", after=mark):
        if e.get("type") in ("error", "assert"):
            log("  console.error: " + " ".join(str(a.get("value", a.get("description", "")))
                                                   for a in e.get("args", [])))
    if args.screenshot:
        os.makedirs(args.screenshot, exist_ok=True)
        path = os.path.join(args.screenshot, "viewer-3d.png")
        with open(path, "wb") as f:
            f.write(v.page.screenshot(full_page=True))
        log(f"  wrote {path}")
    v.page.send("Page.navigate", {"url": "about:blank"})   # no requests in flight at the stop
    # Ctrl-C is how a user stops it; the test's second server gets SIGTERM, the bench's too.
    stops = [(server, signal.SIGINT if not tf else signal.SIGTERM)]
    if not tf:
        second = Server(server.argv, v.cleanup, os.path.join(tmp, f"view-{run_label}-2.log"))
        second.read_url(timeout=min(30, v.cleanup.left()))
        stops.append((second, signal.SIGTERM))
    for s, sig in stops:
        code = s.stop(sig)
        if code != 0:
            failures.append(f"`wvol view` exited {code if code is not None else 'only to SIGKILL'} "
                            f"on {signal.Signals(sig).name} (the contract: 0)")
    figures = {key: summary([float(x) for x in latency.get(key) or []]) for key in ("moving", "still", "slice")}
    figures["first_frame"] = first_ms
    figures["psnr"] = psnr
    return figures


# -- inputs -----------------------------------------------------------------------------------

def prepare_volume(args, tmp, cleanup):
    """The .wvol to view: --volume as is, --volume encoded once into --cache, or a phantom."""
    tools = os.path.dirname(os.path.abspath(args.wvol))
    encode = os.path.join(tools, "wvol-encode")
    if args.volume and args.volume.endswith(".wvol"):
        if not os.path.exists(args.volume):
            raise Skip(f"{args.volume} is absent")
        return os.path.abspath(args.volume)
    if args.volume:
        if not os.path.exists(args.volume):
            raise Skip(f"{args.volume} is absent")
        cache = args.cache or tmp
        os.makedirs(cache, exist_ok=True)
        stem = os.path.basename(args.volume).split(".")[0]
        out = os.path.join(cache, f"{stem}-keep{args.keep:g}.wvol")
        if not os.path.exists(out) or os.path.getmtime(out) < os.path.getmtime(args.volume):
            log(f"viewer e2e: encoding {args.volume} at keep {args.keep:g} -> {out}")
            run_tool([encode, args.volume, "-o", out + ".part", "--keep", f"{args.keep:g}", "-f", "-q"],
                     timeout=min(900, cleanup.left()), what="wvol-encode")
            os.replace(out + ".part", out)
        return os.path.abspath(out)
    head = os.path.join(tmp, "head.nhdr")
    run_tool([args.wvol, "phantom", "--size", str(args.phantom_size), "-o", head, "-f", "-q"], 60, "wvol phantom")
    out = os.path.join(tmp, "head.wvol")
    run_tool([encode, head, "-o", out, "--keep", f"{args.keep:g}", "-f", "-q"], 120, "wvol-encode")
    return out


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("wvol", help="the wvol binary (wvol-encode beside it)")
    p.add_argument("--volume", help="volume to view: a .wvol, or any input wvol-encode reads")
    p.add_argument("--keep", type=float, default=7, help="wvol-encode --keep for --volume (default 7)")
    p.add_argument("--cache", help="directory for the encoded --volume (reused while newer than it)")
    p.add_argument("--phantom-size", type=int, default=96, help="phantom voxels per axis (default 96)")
    p.add_argument("--size", type=int, default=768, help="3D canvas size, &size= (default 768)")
    p.add_argument("--bench", action="store_true", help="latency benchmark: a table against the targets")
    p.add_argument("--tf", default="skin,bone", help="--bench: transfer functions, one run each")
    p.add_argument("--orbits", type=int, default=None, help="orbits per run (default 1; --bench 10)")
    p.add_argument("--slice-steps", type=int, default=None,
                   help="wheel steps per slice (default 3 on axial; --bench 10 on each axis)")
    p.add_argument("--screenshot", metavar="DIR",
                   help="write DIR/viewer-3d.png (whole page) after the flow; --volume defaults to "
                        "../shared/data/vhm_head.nhdr")
    p.add_argument("--timeout", type=float, default=None, help="overall deadline, s (default 240; --bench 900)")
    p.add_argument("--server-cmd", help="argv prefix that replaces `WVOL view` (a stand-in server)")
    p.add_argument("--keep-failed", metavar="DIR", help="keep the temporary directory here on failure")
    p.add_argument("--json", metavar="FILE", help="write the figures as JSON")
    a = p.parse_args(argv)
    if a.screenshot and not a.volume:   # the README's pictures are of the real head
        a.volume = os.path.join(REPO, "..", "shared", "data", "vhm_head.nhdr")
    a.orbits = a.orbits if a.orbits is not None else (10 if a.bench else 1)
    a.slice_steps = a.slice_steps if a.slice_steps is not None else (10 if a.bench else 3)
    a.timeout = a.timeout if a.timeout is not None else (900 if a.bench else 240)
    return a


def _exit_on_signal(sig, _frame):
    raise SystemExit(128 + sig)   # unwinds through main's finally: the cleanup runs


SERVERS = []   # every server started, for their stderr when something fails


def main(argv):
    args = parse_args(argv)
    name = "viewer bench" if args.bench else "viewer e2e"
    if not cdp.find_chromium():
        print(f"{name}: skipped: no chromium on PATH")
        return SKIP
    if not os.path.exists(args.wvol):
        print(f"{name}: FAIL: no {args.wvol}")
        return 1
    cleanup = Cleanup(args.timeout)
    for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
        signal.signal(sig, _exit_on_signal)
    tmp = tempfile.mkdtemp(prefix="wvol-view-e2e-")
    failures = []
    ok = False
    try:
        try:
            browser = cdp.Browser.launch(timeout=min(45, cleanup.left()))
        except cdp.LaunchError as e:
            print(f"{name}: skipped: headless chromium does not start: {e}")
            return SKIP
        cleanup.add(browser.close)
        log(f"{name}: {browser.version.get('product')}; tmp {tmp}")
        file = prepare_volume(args, tmp, cleanup)
        log(f"{name}: viewing {file} at {args.size}x{args.size}")
        if args.bench:
            results = []
            for tf in [t.strip() for t in args.tf.split(",") if t.strip()]:
                fig = flow(args, browser, cleanup, file, tmp, failures, tf=tf, run_label=tf)
                print_figures(tf, fig)
                results.append((tf, fig))
            log("")
            log(f"`wvol view` latency, {os.path.basename(args.volume or file)} (keep {args.keep:g}), "
                f"{args.size}x{args.size} canvas, headless Chromium "
                f"{browser.version.get('product', '').split('/')[-1]} (--disable-gpu), "
                f"{os.cpu_count()} CPUs; {args.orbits} orbits of 20 moves 16 ms apart, "
                f"{args.slice_steps} wheel steps per slice axis:")
            log("")
            log(bench_table(results))
            figures = {tf: fig for tf, fig in results}
        else:
            figures = flow(args, browser, cleanup, file, tmp, failures)
            print_figures("figures", figures)
            failures.extend(sanity_failures(figures))
        if args.json:
            with open(args.json, "w") as f:
                json.dump(figures, f, indent=1)
        ok = not failures
    except Skip as e:
        print(f"{name}: skipped: {e}")
        return SKIP
    except (Failure, cdp.CDPError) as e:
        failures.append(str(e))
    finally:
        cleanup.run()
        if failures and args.keep_failed:
            shutil.copytree(tmp, args.keep_failed, dirs_exist_ok=True)
        shutil.rmtree(tmp, ignore_errors=True)
    if cleanup.expired:
        return 1
    for f in failures:
        print(f"{name}: FAIL: {f}")
    if failures:
        for server in SERVERS:
            tail = server._stderr_tail()
            if tail:
                print(f"{name}: `{shlex.join(server.argv)}` said:{tail}")
    if ok:
        print(f"{name}: passed")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
