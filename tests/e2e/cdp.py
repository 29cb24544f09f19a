"""A small Chrome DevTools Protocol client over --remote-debugging-pipe.

Standard library only. Chromium reads NUL-terminated JSON commands from its fd 3 and writes
replies and events, NUL-terminated, to its fd 4. One reader thread parses what arrives; a
command waits for the reply with its id, events are kept in order for wait_event(). Every
wait has a timeout, and close() always ends the browser (its whole process group).

    with Browser.launch(timeout=30) as browser:
        page = browser.new_page()
        page.navigate("data:text/html,<p>hi")
        print(page.evaluate("document.body.innerText"))
"""
import base64
import fcntl
import json
import os
import shutil
import signal
import subprocess
import tempfile
import threading
import time


class CDPError(RuntimeError):
    """A command answered with an error, a timeout, or a browser that went away."""


class LaunchError(CDPError):
    """The browser could not be started or did not answer: the caller may skip."""


def find_chromium():
    """The first Chromium-family binary on PATH (CHROMIUM overrides), or None."""
    env = os.environ.get("CHROMIUM")
    if env:
        return shutil.which(env)
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable",
                 "headless_shell"):
        path = shutil.which(name)
        if path:
            return path
    return None


def parent_death_prefix(signal_name="TERM"):
    """argv prefix that has the child receive signal_name when the thread that started it
    exits (prctl PR_SET_PDEATHSIG through util-linux's setpriv); [] without setpriv."""
    setpriv = shutil.which("setpriv")
    return [setpriv, f"--pdeathsig={signal_name}", "--"] if setpriv else []


def _group_alive(pgid):
    """Whether process group pgid has a member that is not a zombie (Linux /proc; elsewhere
    whether kill(-pgid, 0) finds any)."""
    try:
        entries = os.listdir("/proc")
    except OSError:
        try:
            os.killpg(pgid, 0)
            return True
        except (ProcessLookupError, PermissionError):
            return False
    for name in entries:
        if not name.isdigit():
            continue
        try:
            with open(f"/proc/{name}/stat", "rb") as f:
                fields = f.read().rsplit(b")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if len(fields) > 2 and int(fields[2]) == pgid and fields[0] != b"Z":
            return True
    return False


def _move_high(fd):
    high = fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, 10)
    os.close(fd)
    return high


def _remaining(deadline):
    return max(0.0, deadline - time.monotonic())


class Browser:
    """One Chromium process and the pipe to it."""

    def __init__(self, proc, to_browser, from_browser, profile_dir):
        self.proc = proc
        self._out = to_browser          # our write end (the browser's fd 3)
        self._in = from_browser         # our read end (the browser's fd 4)
        self._profile_dir = profile_dir
        self._next_id = 0
        self._lock = threading.Lock()   # guards the fields below and writes to the pipe
        self._cond = threading.Condition(self._lock)
        self._replies = {}
        self._events = []               # (seq, message); seq increases by one per event
        self._seq = 0
        self._eof = False
        self._closed = False
        self._reader = threading.Thread(target=self._read_loop, name="cdp-reader", daemon=True)
        self._reader.start()

    # -- launch and close -------------------------------------------------------------------

    @classmethod
    def launch(cls, binary=None, timeout=30.0, window=(1400, 1000), extra_args=()):
        """Starts headless Chromium and waits for Browser.getVersion. LaunchError when the
        binary is missing, exits early or does not answer within timeout seconds. The
        browser gets SIGKILL should this process die first (setpriv --pdeathsig, where
        util-linux has it), so a killed test leaves no browser behind."""
        binary = binary or find_chromium()
        if not binary:
            raise LaunchError("no chromium binary on PATH")
        profile = tempfile.mkdtemp(prefix="wvol-cdp-")
        cmd_r, cmd_w = os.pipe()    # we write commands, the browser reads them on fd 3
        evt_r, evt_w = os.pipe()    # the browser writes on fd 4, we read
        # The child's ends move above 9 first, so that putting them on 3 and 4 cannot
        # overwrite or close one another whatever numbers os.pipe() gave.
        cmd_r, evt_w = (_move_high(fd) for fd in (cmd_r, evt_w))
        args = [binary, "--headless=new", "--remote-debugging-pipe", "--no-sandbox",
                "--disable-gpu", f"--user-data-dir={profile}", f"--window-size={window[0]},{window[1]}",
                "--no-first-run", "--no-default-browser-check", "--disable-extensions",
                "--disable-background-networking", "--disable-sync", "--disable-component-update",
                "--disable-default-apps", "--mute-audio", "--hide-scrollbars",
                # Timers and frames must keep running in a page nobody looks at.
                "--disable-background-timer-throttling", "--disable-renderer-backgrounding",
                "--disable-backgrounding-occluded-windows", *extra_args, "about:blank"]
        # bash puts the pipe ends on fds 3 and 4 (no preexec_fn: other threads may be
        # running; dash takes no fd numbers above 9).
        shell = f'exec "$@" 3<&{cmd_r} 4>&{evt_w} {cmd_r}<&- {evt_w}>&-'
        try:
            proc = subprocess.Popen([*parent_death_prefix("KILL"), "/bin/bash", "-c", shell, "bash",
                                     *args], pass_fds=(cmd_r, evt_w),
                                    stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                    stderr=subprocess.PIPE, start_new_session=True)
        except OSError as e:
            for fd in (cmd_r, cmd_w, evt_r, evt_w):
                os.close(fd)
            shutil.rmtree(profile, ignore_errors=True)
            raise LaunchError(f"cannot start {binary}: {e}") from e
        os.close(cmd_r)
        os.close(evt_w)
        browser = cls(proc, cmd_w, evt_r, profile)
        browser._stderr_tail = []
        browser._stderr_thread = threading.Thread(target=browser._drain_stderr, daemon=True)
        browser._stderr_thread.start()
        try:
            browser.version = browser.send("Browser.getVersion", timeout=timeout)
        except CDPError as e:
            if browser.proc.poll() is not None:
                browser._stderr_thread.join(2.0)   # its last words
            tail = browser.stderr_tail()
            browser.close()
            raise LaunchError(f"{os.path.basename(binary)} did not answer on the DevTools pipe "
                              f"({e}){': ' + tail if tail else ''}") from e
        return browser

    def _drain_stderr(self):
        # Chromium logs freely; keep the last lines for error messages, never block it.
        for raw in self.proc.stderr:
            line = raw.decode("utf-8", "replace").rstrip()
            if line:
                self._stderr_tail = (self._stderr_tail + [line])[-20:]

    def stderr_tail(self, lines=5):
        return " | ".join(self._stderr_tail[-lines:])

    def close(self, timeout=5.0):
        """Browser.close, then SIGTERM and SIGKILL to the process group; idempotent."""
        if self._closed:
            return
        self._closed = True
        if self.proc.poll() is None and not self._eof:
            try:
                self._send_raw({"id": self._take_id(), "method": "Browser.close"})
            except OSError:
                pass
        for sig, wait in ((None, timeout), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
            if sig is not None:
                try:
                    os.killpg(self.proc.pid, sig)   # its own session: renderers and GPU too
                except (ProcessLookupError, PermissionError):
                    pass
            try:
                self.proc.wait(wait)
                break
            except subprocess.TimeoutExpired:
                continue
        # Helpers (zygote, renderers) outlive the main process by a moment while they reap
        # their own children; killed at once, those children would be left as zombies of an
        # init that may never reap them. So: wait for the group, then kill what is left.
        end = time.monotonic() + 3.0
        while _group_alive(self.proc.pid) and time.monotonic() < end:
            time.sleep(0.05)
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        for fd in (self._out, self._in):
            try:
                os.close(fd)
            except OSError:
                pass
        shutil.rmtree(self._profile_dir, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- the pipe ---------------------------------------------------------------------------

    def _read_loop(self):
        buf = b""
        try:
            while True:
                chunk = os.read(self._in, 1 << 20)
                if not chunk:
                    break
                buf += chunk
                while True:
                    end = buf.find(b"\0")
                    if end < 0:
                        break
                    raw, buf = buf[:end], buf[end + 1:]
                    try:
                        msg = json.loads(raw)
                    except ValueError:
                        continue
                    with self._cond:
                        if "id" in msg:
                            self._replies[msg["id"]] = msg
                        else:
                            self._seq += 1
                            self._events.append((self._seq, msg))
                            if len(self._events) > 20000:   # a long run: keep the newest
                                del self._events[:10000]
                        self._cond.notify_all()
        except OSError:
            pass
        finally:
            with self._cond:
                self._eof = True
                self._cond.notify_all()

    def _take_id(self):
        with self._lock:
            self._next_id += 1
            return self._next_id

    def _send_raw(self, msg):
        data = json.dumps(msg).encode() + b"\0"
        with self._lock:
            view = memoryview(data)
            while view:
                n = os.write(self._out, view)
                view = view[n:]

    def send(self, method, params=None, session_id=None, timeout=10.0):
        """Sends one command and returns its result; CDPError on an error reply, a timeout or
        a browser that has gone."""
        msg_id = self._take_id()
        msg = {"id": msg_id, "method": method, "params": params or {}}
        if session_id:
            msg["sessionId"] = session_id
        if self._eof or self.proc.poll() is not None:
            raise CDPError(f"{method}: the browser has exited")
        try:
            self._send_raw(msg)
        except OSError as e:
            raise CDPError(f"{method}: cannot write to the browser ({e})") from e
        deadline = time.monotonic() + timeout
        with self._cond:
            while msg_id not in self._replies:
                if self._eof:
                    raise CDPError(f"{method}: the browser closed the pipe")
                left = _remaining(deadline)
                if left <= 0:
                    raise CDPError(f"{method}: no reply within {timeout:g} s")
                self._cond.wait(min(left, 0.5))
            reply = self._replies.pop(msg_id)
        if "error" in reply:
            err = reply["error"]
            raise CDPError(f"{method}: {err.get('message')} {err.get('data', '')}".strip())
        return reply.get("result", {})

    def event_mark(self):
        """A position in the event stream: wait_event(after=mark) sees only later events."""
        with self._lock:
            return self._seq

    def events(self, method=None, session_id=None, after=0):
        """The kept events (params) after a mark, optionally of one method and session."""
        with self._lock:
            return [m.get("params", {}) for seq, m in self._events if seq > after
                    and (method is None or m.get("method") == method)
                    and (session_id is None or m.get("sessionId") == session_id)]

    def wait_event(self, method, session_id=None, after=0, predicate=None, timeout=10.0):
        """The params of the first event of method after the mark (that predicate accepts);
        CDPError on timeout."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while True:
                for seq, m in self._events:
                    if (seq > after and m.get("method") == method
                            and (session_id is None or m.get("sessionId") == session_id)
                            and (predicate is None or predicate(m.get("params", {})))):
                        return m.get("params", {})
                if self._eof:
                    raise CDPError(f"waiting for {method}: the browser closed the pipe")
                left = _remaining(deadline)
                if left <= 0:
                    raise CDPError(f"no {method} within {timeout:g} s")
                self._cond.wait(min(left, 0.5))

    # -- pages ------------------------------------------------------------------------------

    def new_page(self, width=1400, height=1000, timeout=10.0):
        """A new tab, attached in flatten mode, with Page and Runtime enabled and the
        viewport set to width x height CSS px at device scale factor 1."""
        target = self.send("Target.createTarget", {"url": "about:blank"}, timeout=timeout)
        attached = self.send("Target.attachToTarget",
                             {"targetId": target["targetId"], "flatten": True}, timeout=timeout)
        page = Page(self, target["targetId"], attached["sessionId"])
        page.send("Page.enable")
        page.send("Runtime.enable")
        page.send("Emulation.setDeviceMetricsOverride",
                  {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False})
        return page


class JSError(CDPError):
    """An exception thrown by evaluated JavaScript."""


class Page:
    """One attached target (a tab); commands carry its sessionId."""

    def __init__(self, browser, target_id, session_id):
        self.browser = browser
        self.target_id = target_id
        self.session_id = session_id

    def send(self, method, params=None, timeout=10.0):
        return self.browser.send(method, params, session_id=self.session_id, timeout=timeout)

    def wait_event(self, method, after=0, predicate=None, timeout=10.0):
        return self.browser.wait_event(method, self.session_id, after, predicate, timeout)

    def events(self, method=None, after=0):
        return self.browser.events(method, self.session_id, after)

    def navigate(self, url, timeout=20.0):
        """Page.navigate and wait for the load event."""
        mark = self.browser.event_mark()
        result = self.send("Page.navigate", {"url": url}, timeout=timeout)
        if result.get("errorText"):
            raise CDPError(f"navigate {url}: {result['errorText']}")
        self.wait_event("Page.loadEventFired", after=mark, timeout=timeout)
        return result

    def evaluate(self, expression, await_promise=False, timeout=10.0):
        """The value of a JavaScript expression (by value: JSON-able results only); JSError
        when it throws."""
        result = self.send("Runtime.evaluate",
                           {"expression": expression, "returnByValue": True,
                            "awaitPromise": await_promise, "userGesture": True,
                            "timeout": int(timeout * 1000)},
                           timeout=timeout + 2)
        if "exceptionDetails" in result:
            d = result["exceptionDetails"]
            text = d.get("exception", {}).get("description") or d.get("text", "exception")
            raise JSError(f"{expression[:80]!r}: {text}")
        return result.get("result", {}).get("value")

    def wait_for(self, expression, timeout=10.0, interval=0.02, what=None):
        """Polls until the expression is truthy and returns its value; CDPError on timeout.
        An expression that throws counts as not yet true (the page may still be loading)."""
        deadline = time.monotonic() + timeout
        last_error = None
        while True:
            try:
                value = self.evaluate(expression, timeout=max(1.0, min(5.0, _remaining(deadline))))
                if value:
                    return value
            except JSError as e:
                last_error = e
            if time.monotonic() >= deadline:
                why = f" (last error: {last_error})" if last_error else ""
                raise CDPError(f"timed out after {timeout:g} s waiting for {what or expression}{why}")
            time.sleep(interval)

    # -- input ------------------------------------------------------------------------------

    def mouse(self, kind, x, y, button="none", buttons=0, modifiers=0, click_count=0, **extra):
        """Input.dispatchMouseEvent: kind is mousePressed, mouseReleased, mouseMoved or
        mouseWheel; x, y in CSS px of the viewport."""
        params = {"type": kind, "x": x, "y": y, "button": button, "buttons": buttons,
                  "modifiers": modifiers, "clickCount": click_count, **extra}
        self.send("Input.dispatchMouseEvent", params)

    def drag(self, start, end, steps=20, interval=0.016, button="left", modifiers=0):
        """Press at start, steps moves to end about interval seconds apart, release."""
        mask = {"left": 1, "right": 2, "middle": 4}[button]
        x0, y0 = start
        x1, y1 = end
        self.mouse("mouseMoved", x0, y0, modifiers=modifiers)
        self.mouse("mousePressed", x0, y0, button=button, buttons=mask, modifiers=modifiers,
                   click_count=1)
        t = time.monotonic()
        for i in range(1, steps + 1):
            t += interval
            time.sleep(max(0.0, t - time.monotonic()))
            f = i / steps
            self.mouse("mouseMoved", x0 + (x1 - x0) * f, y0 + (y1 - y0) * f, button=button,
                       buttons=mask, modifiers=modifiers)
        self.mouse("mouseReleased", x1, y1, button=button, buttons=0, modifiers=modifiers,
                   click_count=1)

    def wheel(self, x, y, delta_y=100.0, delta_x=0.0):
        self.mouse("mouseWheel", x, y, deltaX=delta_x, deltaY=delta_y)

    def element_center(self, selector):
        """(x, y) of the centre of the element's bounding box, or None when absent."""
        r = self.evaluate(f"""(() => {{
            const e = document.querySelector({json.dumps(selector)});
            if (!e) return null;
            const b = e.getBoundingClientRect();
            return [b.left + b.width / 2, b.top + b.height / 2, b.width, b.height];
        }})()""")
        return None if r is None else (r[0], r[1])

    def screenshot(self, full_page=True, timeout=20.0):
        """PNG bytes of the viewport, or of the whole document when full_page."""
        params = {"format": "png"}
        if full_page:
            m = self.send("Page.getLayoutMetrics")
            size = m.get("cssContentSize") or m.get("contentSize")
            params.update(captureBeyondViewport=True,
                          clip={"x": 0, "y": 0, "width": size["width"], "height": size["height"],
                                "scale": 1})
        return base64.b64decode(self.send("Page.captureScreenshot", params, timeout=timeout)["data"])
