"""mimic studio's server without a browser (Python's urllib): the token (403 otherwise), paths
that leave the studio's folder (refused, for every file parameter), a second client while a job
runs, saving over a file (asks first, atomic), exact frames, and bad input (a missing video, a file
GStreamer cannot decode) reported by the command and the API."""
import os
import sys
import threading
import time
import unittest

sys.path.insert(0, os.path.dirname(__file__))
import studio_util as su  # noqa: E402


def profile_from_truth(studio, truth_row, names):
    """The profile a person makes: frame 0's blobs, each named after the nearest true marker."""
    s, sug = studio.request("GET", "/api/suggest?n=0")
    assert s == 200, sug
    markers = []
    for k, name in enumerate(names):
        tx, ty = truth_row[2][k]
        b = min(sug["blobs"], key=lambda b: (b["x"] - tx) ** 2 + (b["y"] - ty) ** 2)
        markers.append({"name": name, "h": b["h"], "s": b["s"], "v": b["v"], "size": b["size"],
                        "position": b["position"]})
    return {"markers": markers, "frame_height": sug["frame_height"], "bones": []}


class Server(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = su.fresh_dir("studio-server")
        cls.video, cls.truth = su.render_video(cls.dir, behaviours="M1")
        cls.names, cls.rows = su.read_marker_csv(cls.truth)
        cls.outside = su.fresh_dir("studio-server-outside")
        os.symlink(cls.outside, os.path.join(cls.dir, "link"))
        cls.studio = su.Studio(["take.mp4"], cls.dir)
        j = cls.studio.wait_job("open", 60)
        assert j["state"] == "done", j
        cls.profile = profile_from_truth(cls.studio, cls.rows[0], cls.names)

    @classmethod
    def tearDownClass(cls):
        cls.studio.stop()

    def test_bad_token_is_403(self):
        s = self.studio
        wrong = ("0" if s.token[0] != "0" else "1") + s.token[1:]
        for path in ("/", "/studio.js", "/api/state", "/api/frame?n=0", "/api/video",
                     "/api/suggest?n=0"):
            for token in (None, wrong, s.token[:-1], s.token + "0", ""):
                status, body = s.request("GET", path, token=token if token else None)
                self.assertEqual(status, 403, (path, token))
            # A wrong token in the query is refused too.
            status, _ = s.request("GET", path + ("&" if "?" in path else "?") + "token=" + wrong,
                                  token=None)
            self.assertEqual(status, 403, path)
        status, body = s.request("GET", "/api/state", token=None)
        self.assertIn(b"token", body)
        status, _ = s.request("POST", "/api/save", {"kind": "ranges", "path": "x.csv",
                                                    "data": []}, token=wrong)
        self.assertEqual(status, 403)
        self.assertFalse(os.path.exists(os.path.join(self.dir, "x.csv")))

    def test_the_token_and_its_cookie(self):
        s = self.studio
        status, page = s.request("GET", "/?token=" + s.token, token=None)
        self.assertEqual(status, 200)
        self.assertIn(b"mimic studio", page)
        cookie = "mimic_studio_%s=%s" % (s.base.rsplit(":", 1)[1], s.token)
        # The page's own files come with the cookie; a POST needs the header, not the cookie.
        status, _ = s.request("GET", "/studio.css", token=None, headers={"Cookie": cookie})
        self.assertEqual(status, 200)
        status, _ = s.request("POST", "/api/stop", {}, token=None, headers={"Cookie": cookie})
        self.assertEqual(status, 403)

    def test_paths_outside_the_folder_are_refused(self):
        s = self.studio
        bad = ["../escape.csv", "/tmp/escape.csv", "a/../../escape.csv", "link/escape.csv",
               os.path.join(self.outside, "escape.csv"), "..", "/", "", "x\x01.csv"]
        ranges = [{"start": 0.5, "end": 1.0, "label": "M1"}]
        for p in bad:
            cases = [
                ("POST", "/api/save", {"kind": "ranges", "path": p, "data": ranges}),
                ("POST", "/api/save", {"kind": "profile", "path": p, "data": self.profile}),
                ("GET", "/api/load?kind=ranges&path=" + urlq(p), None),
                ("GET", "/api/load?kind=profile&path=" + urlq(p), None),
                ("GET", "/api/load?kind=layout&path=" + urlq(p), None),
                ("GET", "/api/model?path=" + urlq(p), None),
                ("POST", "/api/open", {"path": p}),
                ("POST", "/api/train", {"model": p, "profile": self.profile, "ranges": ranges}),
                ("POST", "/api/classify", {"model": p, "profile": self.profile}),
                ("POST", "/api/learn", {"model": p, "profile": self.profile,
                                        "corrections": ranges}),
            ]
            for method, path, body in cases:
                status, j = s.request(method, path, body)
                self.assertEqual(status, 403, (p, path, j))
                self.assertTrue(j.get("refused"), j)
        self.assertEqual(os.listdir(self.outside), [])
        self.assertFalse(os.path.exists(os.path.join(os.path.dirname(self.dir), "escape.csv")))
        self.assertFalse(os.path.exists("/tmp/escape.csv"))
        status, j = s.request("GET", "/api/load?kind=ranges&path=../../../../etc/passwd")
        self.assertEqual(status, 403)

    def test_saving_over_a_file_asks_first_and_is_atomic(self):
        s = self.studio
        path = os.path.join(self.dir, "asked.csv")
        one = [{"start": 0.5, "end": 1.0, "label": "M1"}]
        two = [{"start": 0.5, "end": 1.0, "label": "M1"}, {"start": 1.0, "end": 2.0, "label": "b"}]
        status, j = s.request("POST", "/api/save", {"kind": "ranges", "path": "asked.csv",
                                                    "data": one})
        self.assertEqual(status, 200, j)
        first = open(path).read()
        status, j = s.request("POST", "/api/save", {"kind": "ranges", "path": "asked.csv",
                                                    "data": two})
        self.assertEqual(status, 409)
        self.assertTrue(j["exists"])
        self.assertEqual(open(path).read(), first, "not replaced without a yes")
        status, j = s.request("POST", "/api/save", {"kind": "ranges", "path": "asked.csv",
                                                    "data": two, "overwrite": True})
        self.assertEqual(status, 200)
        self.assertIn("1,2,b", open(path).read())
        # Nothing beside it: the write went through a temporary file and a rename.
        leftovers = [f for f in os.listdir(self.dir) if f.startswith("asked") and f != "asked.csv"]
        self.assertEqual(leftovers, [])
        # Ranges the reader would refuse are never written.
        for data, why in (([{"start": 0, "end": 2, "label": "a"}, {"start": 1, "end": 3,
                                                                    "label": "b"}], "overlap"),
                          ([{"start": 0, "end": 1, "label": "a,b"}], "','"),
                          ([{"start": 2, "end": 1, "label": "a"}], "not after")):
            status, j = s.request("POST", "/api/save", {"kind": "ranges", "path": "bad.csv",
                                                        "data": data})
            self.assertEqual(status, 422, j)
            self.assertIn(why, j["error"])
        self.assertFalse(os.path.exists(os.path.join(self.dir, "bad.csv")))

    def test_files_read_back_and_any_layout_works(self):
        s = self.studio
        status, j = s.request("POST", "/api/save", {"kind": "profile", "path": "rb.profile.yaml",
                                                    "data": self.profile, "overwrite": True})
        self.assertEqual(status, 200, j)
        status, j = s.request("GET", "/api/load?kind=profile&path=rb.profile.yaml")
        self.assertEqual(status, 200, j)
        self.assertEqual([m["name"] for m in j["profile"]["markers"]], self.names)
        for a, b in zip(j["profile"]["markers"], self.profile["markers"]):
            self.assertAlmostEqual(a["h"][0], b["h"][0], places=4)
            self.assertAlmostEqual(a["size"], b["size"], places=4)
        ranges = [{"start": 0.5, "end": 1.25, "label": "raise right hand"},
                  {"start": 1.25, "end": 3.0, "label": "M2+M5"}]
        status, j = s.request("POST", "/api/save", {"kind": "ranges", "path": "rb.csv",
                                                    "data": ranges, "overwrite": True})
        self.assertEqual(status, 200, j)
        status, j = s.request("GET", "/api/load?kind=ranges&path=rb.csv")
        self.assertEqual(j["ranges"], ranges)
        # Any layout file (docs/formats.md): its names and bones replace the humanoid's.
        with open(os.path.join(self.dir, "arm.layout.yaml"), "w") as f:
            f.write("dims: 2\nmarkers: [shoulder, elbow, wrist]\n"
                    "bones: [[shoulder, elbow], [elbow, wrist]]\n")
        status, j = s.request("GET", "/api/load?kind=layout&path=arm.layout.yaml")
        self.assertEqual(status, 200, j)
        self.assertEqual(s.state()["layout"]["names"], ["shoulder", "elbow", "wrist"])
        self.assertEqual(s.state()["layout"]["bones"], [["shoulder", "elbow"], ["elbow", "wrist"]])
        # A layout with a rest pose (what `markers suggest` names by; the page names by hand, so
        # it uses the names and bones): loaded, and the file is left as it was (the studio reads
        # layouts and never writes one, so nothing of a user's layout is lost).
        rest_text = ("dims: 2\nmarkers: [shoulder, elbow, wrist]\n"
                     "bones: [[shoulder, elbow], [elbow, wrist]]\n"
                     "rest:\n  shoulder: [0, -0.8]\n  elbow: [0, -0.6]\n  wrist: [0, -0.45]\n")
        with open(os.path.join(self.dir, "rest.layout.yaml"), "w") as f:
            f.write(rest_text)
        status, j = s.request("GET", "/api/load?kind=layout&path=rest.layout.yaml")
        self.assertEqual(status, 200, j)
        self.assertEqual(s.state()["layout"]["names"], ["shoulder", "elbow", "wrist"])
        with open(os.path.join(self.dir, "rest.layout.yaml")) as f:
            self.assertEqual(f.read(), rest_text)
        status, j = s.request("POST", "/api/save", {"kind": "layout", "path": "rest.layout.yaml",
                                                    "data": {}, "overwrite": True})
        self.assertEqual(status, 400, j)
        with open(os.path.join(self.dir, "rest.layout.yaml")) as f:
            self.assertEqual(f.read(), rest_text)
        # A damaged rest pose is refused naming its line, as markers suggest refuses it.
        with open(os.path.join(self.dir, "badrest.layout.yaml"), "w") as f:
            f.write(rest_text.replace("elbow: [0, -0.6]", "elbow: [0]"))
        status, j = s.request("GET", "/api/load?kind=layout&path=badrest.layout.yaml")
        self.assertEqual(status, 422, j)
        self.assertIn("badrest.layout.yaml:6", j["error"])
        with open(os.path.join(self.dir, "bad.layout.yaml"), "w") as f:
            f.write("dims: 2\nmarkers: [a, b]\nbones: [[a, c]]\n")
        status, j = s.request("GET", "/api/load?kind=layout&path=bad.layout.yaml")
        self.assertEqual(status, 422)
        self.assertIn("bad.layout.yaml:3", j["error"])
        status, j = s.request("POST", "/api/layout/builtin", {})
        self.assertEqual(s.state()["layout"]["names"], self.names)

    def test_bones_are_saved_in_the_profile(self):
        s = self.studio
        profile = dict(self.profile, bones=[["head", "neck"], ["neck", "waist"]])
        status, j = s.request("POST", "/api/save", {"kind": "profile", "path": "bones.yaml",
                                                    "data": profile, "overwrite": True})
        self.assertEqual(status, 200, j)
        self.assertIn("bones: [[head, neck], [neck, waist]]",
                      open(os.path.join(self.dir, "bones.yaml")).read().replace('"', ""))
        status, j = s.request("GET", "/api/load?kind=profile&path=bones.yaml")
        self.assertEqual(j["profile"]["bones"], [["head", "neck"], ["neck", "waist"]])
        status, j = s.request("POST", "/api/save", {
            "kind": "profile", "path": "bones2.yaml", "overwrite": True,
            "data": dict(self.profile, bones=[["head", "nose"]])})
        self.assertEqual(status, 422)
        self.assertIn("'nose' is not a named marker", j["error"])

    def test_frames_are_exact(self):
        """markertrack's detector on frame n (the studio's exact decoded frame, reached by seeking
        back and forth) finds the moving markers where the renderer put them in frame n, not in
        n - 1 or n + 1."""
        s = self.studio
        hand = self.names.index("r_hand")
        moving = [i for i in range(1, len(self.rows) - 1)
                  if dist(self.rows[i][2][hand], self.rows[i + 1][2][hand]) > 1.5 and
                  dist(self.rows[i][2][hand], self.rows[i - 1][2][hand]) > 1.5]
        self.assertGreater(len(moving), 10)
        picks = [moving[len(moving) // 2], moving[0], moving[-1], moving[len(moving) // 3]]
        for n in picks:
            status, j = s.request("POST", "/api/preview", {"frame": n, "profile": self.profile})
            self.assertEqual(status, 200, j)
            checked = 0
            for k, m in enumerate(j["markers"]):
                prev, here, nxt = (self.rows[i][2][k] for i in (n - 1, n, n + 1))
                if not m["visible"] or None in (prev, here, nxt):
                    continue
                if dist(prev, here) < 1.5 or dist(here, nxt) < 1.5:
                    continue  # not moving: any frame would do
                at = (m["x"], m["y"])
                self.assertLess(dist(at, here), 1.0, (n, self.names[k]))
                self.assertLess(dist(at, here), dist(at, prev), (n, self.names[k]))
                self.assertLess(dist(at, here), dist(at, nxt), (n, self.names[k]))
                checked += 1
            self.assertGreaterEqual(checked, 1, "frame %d: no moving marker seen" % n)
        status, jpeg = s.request("GET", "/api/frame?n=%d" % picks[0])
        self.assertEqual(status, 200)
        self.assertEqual(jpeg[:2], b"\xff\xd8")
        self.assertEqual(s.request("GET", "/api/frame?n=%d" % len(self.rows))[0], 404)
        self.assertEqual(s.request("GET", "/api/frame?n=abc")[0], 400)
        self.assertNotIn("times", s.state()["video"], "the times only when asked for")
        status, st = s.request("GET", "/api/state?times=1")
        st = st["video"]
        self.assertEqual(st["frames"], len(self.rows))
        self.assertEqual([round(t, 6) for t in st["times"]], [round(r[0], 6) for r in self.rows])

    def test_a_second_client_while_a_job_runs(self):
        s = self.studio
        status, j = s.request("POST", "/api/track", {"profile": self.profile})
        self.assertEqual(status, 200, j)
        # The other client sees the job and cannot start a second one.
        status, j = s.request("POST", "/api/track", {"profile": self.profile})
        if status == 409:
            self.assertIn("busy", j["error"])
        else:  # the first one already ended (a fast machine): no overlap to test
            self.assertEqual(status, 200)
        errors = []

        def client(k):
            for i in range(15):
                for path in ("/api/state", "/api/frame?n=%d" % ((7 * i + k) % len(self.rows))):
                    st, _ = s.request("GET", path)
                    if st != 200:
                        errors.append((k, path, st))

        threads = [threading.Thread(target=client, args=(k,)) for k in range(2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        self.assertEqual(errors, [])
        j = s.wait_job("track", 120)
        self.assertEqual(j["state"], "done", j)
        status, tracks = s.request("GET", "/api/tracks")
        self.assertEqual(status, 200)
        self.assertGreaterEqual(tracks["found_all"], 0.99)
        self.assertEqual(tracks["names"], self.names)


def dist(a, b):
    return ((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2) ** 0.5


def urlq(p):
    import urllib.parse
    return urllib.parse.quote(p, safe="")


class BadInput(unittest.TestCase):
    def run_studio(self, args, folder):
        s = su.Studio(args, folder)
        try:
            j = s.wait_job("open", 60)
            state = s.state()
            status, sug = s.request("GET", "/api/suggest?n=0")
        finally:
            s.stop()
        return j, state, status, sug, s.stderr()

    def test_a_missing_video(self):
        d = su.fresh_dir("studio-missing")
        j, state, status, sug, err = self.run_studio(["nothere.mp4"], d)
        self.assertEqual(j["state"], "failed")
        self.assertIn("nothere.mp4: no such file", state["video"]["error"])
        self.assertFalse(state["video"]["ready"])
        self.assertIn("nothere.mp4: no such file", err, "the command says so")
        self.assertEqual(status, 409)
        self.assertIn("no such file", sug["error"])

    def test_a_file_gstreamer_cannot_decode(self):
        d = su.fresh_dir("studio-undecodable")
        with open(os.path.join(d, "notes.mp4"), "w") as f:
            f.write("these are notes, not a video\n" * 50)
        j, state, status, sug, err = self.run_studio(["notes.mp4"], d)
        self.assertEqual(j["state"], "failed")
        self.assertIn("notes.mp4: GStreamer cannot decode it", state["video"]["error"])
        self.assertIn("notes.mp4: GStreamer cannot decode it", err)
        self.assertEqual(status, 409)

    def test_no_video_then_open_one(self):
        d = su.fresh_dir("studio-open")
        su.render_video(d, behaviours="M4")
        s = su.Studio([], d)
        try:
            self.assertIn("no video given", s.stderr())
            status, j = s.request("POST", "/api/open", {"path": "take.mp4"})
            self.assertEqual(status, 200, j)
            self.assertEqual(s.wait_job("open", 60)["state"], "done")
            self.assertTrue(s.state()["video"]["ready"])
        finally:
            s.stop()


# A camera without a camera: humanoidsrc as a live source in place of v4l2src.
FAKE_CAMERA = {"MIMIC_STUDIO_CAMERA_SOURCE":
               "humanoidsrc is-live=true behaviours=M1 ! "
               "video/x-raw,format=BGR,width=320,height=240,framerate=30/1"}


class CameraTakes(unittest.TestCase):
    def test_record_a_take_then_work_on_it(self):
        d = su.fresh_dir("studio-camera")
        s = su.Studio(["--camera", "/dev/video-test"], d, FAKE_CAMERA)
        try:
            deadline = time.time() + 20
            while True:
                status, jpeg = s.request("GET", "/api/live")
                if status == 200 or time.time() > deadline:
                    break
                time.sleep(0.2)
            self.assertEqual(status, 200, jpeg)
            self.assertEqual(jpeg[:2], b"\xff\xd8")
            cam = s.state()["camera"]
            self.assertEqual(cam["device"], "/dev/video-test")
            self.assertFalse(cam["recording"])
            self.assertEqual(s.request("POST", "/api/record", {"path": "../take.mp4"})[0], 403)
            status, j = s.request("POST", "/api/record", {"path": "take.mp4"})
            self.assertEqual(status, 200, j)
            self.assertTrue(s.state()["camera"]["recording"])
            time.sleep(2.0)
            status, j = s.request("POST", "/api/record/stop", {})
            self.assertEqual(status, 200, j)
            self.assertEqual(j["recorded"], "take.mp4")
            self.assertEqual(s.wait_job("open", 60)["state"], "done")
            v = s.state()["video"]
            self.assertTrue(v["ready"])
            self.assertGreater(v["frames"], 30, "about 2 s at 30 fps")
            status, j = s.request("POST", "/api/record", {"path": "take.mp4"})
            self.assertEqual(status, 409, "recording over a take asks first")
        finally:
            s.stop()
        self.assertIn("recorded", s.stderr())

    def test_a_camera_that_is_not_there(self):
        d = su.fresh_dir("studio-no-camera")
        s = su.Studio(["--camera", "/dev/nothere"], d)
        code = s.proc.wait(timeout=30)
        s.stop()
        self.assertEqual(code, 1)
        self.assertIn("camera /dev/nothere", s.stderr())


if __name__ == "__main__":
    unittest.main(verbosity=2)
