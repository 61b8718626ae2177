"""Shared parts of the studio tests: a video rendered by humanoidsrc, a running `mimic studio`,
and small HTTP helpers (Python's standard library only)."""
import json
import os
import re
import shutil
import signal
import subprocess
import time
import urllib.error
import urllib.request

MIMIC = os.environ.get("MIMIC_CLI", "mimic")
PLUGIN_DIR = os.environ.get("MIMIC_PLUGIN_DIR", "")


def env():
    e = dict(os.environ)
    if PLUGIN_DIR:
        e["GST_PLUGIN_PATH"] = PLUGIN_DIR
    return e


def gst(folder, launch, **paths):
    """Runs a gst-launch-1.0 description through `mimic run` (a `launch:` pipeline file), so the
    sanitizer build's plugin is loaded by the sanitizer build's executable. `paths` become path
    parameters ${name} (dashes for underscores)."""
    gst.count = getattr(gst, "count", 0) + 1
    spec = os.path.join(folder, "gst-%d.yaml" % gst.count)
    names = {k.replace("_", "-"): v for k, v in paths.items()}
    with open(spec, "w") as f:
        f.write("params: {%s}\n" % ", ".join("%s: {path: true}" % k for k in names))
        f.write("launch: %s\n" % launch)
    args = [MIMIC, "run", spec, "-q"]
    for k, v in names.items():
        args += ["--set", "%s=%s" % (k, v)]
    subprocess.run(args, check=True, env=env(), timeout=180, cwd=folder)


def render_video(folder, behaviours="M1,M2", name="take.mp4", duration=None):
    """humanoidsrc performs `behaviours` once (rest before each), 320x240 at 30 fps, camera noise;
    x264 in MP4, the kind of file a user brings. Also writes the ground truth as a marker CSV."""
    video = os.path.join(folder, name)
    truth = os.path.join(folder, "truth.csv")
    gst(folder,
        "humanoidsrc repetitions=1 behaviours=%s noise=2 seed=3%s "
        "! video/x-raw,format=BGR,width=320,height=240,framerate=30/1 ! tee name=t "
        "t. ! queue ! videoconvert ! x264enc speed-preset=ultrafast ! mp4mux "
        "! filesink location=${video} "
        "t. ! queue ! markerenc meta=truth ! filesink location=${truth}"
        % (behaviours, "" if duration is None else " duration=%g" % duration),
        video=video, truth=truth)
    return video, truth


def read_marker_csv(path):
    """(names, rows) of a marker CSV; each row is (time, label, [(x, y) or None per marker])."""
    names, rows = [], []
    with open(path) as f:
        for line in f:
            line = line.rstrip("\n")
            if line.startswith("# markers:"):
                names = line.split(":", 1)[1].strip().split(",")
            if not line or line.startswith("#") or line.startswith("time,"):
                continue
            fields = line.split(",")
            pos = []
            for k in range(len(names)):
                x, y = fields[2 + 3 * k], fields[3 + 3 * k]
                pos.append(None if x in ("", "nan") else (float(x), float(y)))
            rows.append((float(fields[0]), fields[1], pos))
    return names, rows


class Studio:
    """`mimic studio ARGS` in `cwd`, on a free port; .url, .base, .token; stop() ends it."""

    def __init__(self, args, cwd, extra_env=None):
        self.cwd = cwd
        self.out = open(os.path.join(cwd, "studio.out"), "w+")
        self.err_path = os.path.join(cwd, "studio.err")
        self.err = open(self.err_path, "w+")
        e = env()
        e.update(extra_env or {})
        self.proc = subprocess.Popen([MIMIC, "studio", "--port", "0"] + args, cwd=cwd, env=e,
                                     stdout=self.out, stderr=self.err)
        deadline = time.time() + 30
        self.url = None
        while time.time() < deadline and self.proc.poll() is None:
            self.out.seek(0)
            m = re.search(r"open (http://\S+)", self.out.read())
            if m:
                self.url = m.group(1)
                break
            time.sleep(0.05)
        if not self.url:
            # It may have printed the URL and ended between two looks (a camera that fails at once).
            self.out.seek(0)
            m = re.search(r"open (http://\S+)", self.out.read())
            self.url = m.group(1) if m else None
        if not self.url:
            raise RuntimeError("mimic studio printed no URL: " + self.stderr())
        self.base = self.url.split("/?")[0]
        self.token = self.url.split("token=")[1]

    def stderr(self):
        if not self.err.closed:
            self.err.flush()
        with open(self.err_path) as f:
            return f.read()

    def request(self, method, path, body=None, token=True, headers=None):
        """(status, parsed JSON or bytes) of one request."""
        h = dict(headers or {})
        if token is True:
            h["X-Mimic-Token"] = self.token
        elif token:
            h["X-Mimic-Token"] = token
        data = None
        if body is not None:
            data = json.dumps(body).encode()
            h["Content-Type"] = "application/json"
        req = urllib.request.Request(self.base + path, data=data, headers=h, method=method)
        try:
            with urllib.request.urlopen(req, timeout=30) as r:
                status, raw, ctype = r.status, r.read(), r.headers.get("Content-Type", "")
        except urllib.error.HTTPError as e:
            status, raw, ctype = e.code, e.read(), e.headers.get("Content-Type", "")
        if "json" in ctype:
            return status, json.loads(raw)
        return status, raw

    def state(self):
        s, j = self.request("GET", "/api/state")
        assert s == 200, (s, j)
        return j

    def wait_job(self, kind, timeout=120):
        """Waits until the last job (of `kind`) ended; returns its state."""
        deadline = time.time() + timeout
        while time.time() < deadline:
            j = self.state()["job"]
            if j["kind"] == kind and j["state"] != "running":
                return j
            time.sleep(0.1)
        raise AssertionError(kind + " did not end in %d s" % timeout)

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.out.close()
        self.err.close()
        return self.proc.returncode


def fresh_dir(name):
    base = os.environ.get("MIMIC_TEST_TMP", "/tmp")
    d = os.path.join(base, name)
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(d)
    return d
