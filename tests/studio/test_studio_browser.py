"""mimic studio in a real browser: Debian's Chromium, headless, driven through chromedriver by
Selenium (python3-selenium). A person's session on a video humanoidsrc rendered: find the blobs,
click the markers and name them, accept the bones, save the profile; label two behaviours with
the timeline, frame steps and the mark buttons, save the ranges; train, classify, correct the
decision on the unlabelled third behaviour and learn it. The files are then checked without the
studio: the profile tracks the video with markertrack (a launch line through `mimic run`) at 99% found or better, the
ranges file is the two ranges marked, and the correction was learned into the model (classified
again, the video reads M1, M2, M3).

Skips (exit 77) with a message when chromium or chromedriver is missing. Screenshots go to
$MIMIC_STUDIO_SCREENSHOTS (docs/studio/ when regenerating the docs) or the test folder.
"""
import os
import shutil
import sys
import tempfile
import time
import unittest

sys.path.insert(0, os.path.dirname(__file__))
import studio_util as su  # noqa: E402

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
DRIVER = shutil.which("chromedriver") or "/usr/bin/chromedriver"
if not (os.path.exists(CHROMIUM) and os.path.exists(DRIVER)):
    print("SKIP: the browser tests need Debian's chromium and chromium-driver (make deps)")
    sys.exit(77)
try:
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support import expected_conditions as EC
    from selenium.webdriver.support.ui import Select, WebDriverWait
except ImportError:
    print("SKIP: the browser tests need python3-selenium (make deps)")
    sys.exit(77)


def browser(profile_dir):
    o = webdriver.ChromeOptions()
    # As root on a machine without a network: no sandbox, no GPU, no background connections.
    for a in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
              "--disable-background-networking", "--disable-component-update", "--disable-sync",
              "--disable-dev-shm-usage", "--window-size=1400,900", "--autoplay-policy=no-user-gesture-required",
              "--user-data-dir=" + profile_dir):
        o.add_argument(a)
    o.binary_location = CHROMIUM
    return webdriver.Chrome(service=Service(DRIVER), options=o)


class StudioInBrowser(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = su.fresh_dir("studio-browser")
        cls.shots = os.environ.get("MIMIC_STUDIO_SCREENSHOTS") or cls.dir
        os.makedirs(cls.shots, exist_ok=True)
        cls.video, cls.truth = su.render_video(cls.dir, behaviours="M1,M2,M3", duration=3)
        cls.studio = su.Studio(["take.mp4"], cls.dir)
        cls.chrome_dir = tempfile.mkdtemp(prefix="mimic-chromium-")
        cls.d = browser(cls.chrome_dir)
        cls.d.set_window_size(1400, 900)

    @classmethod
    def tearDownClass(cls):
        cls.d.quit()
        shutil.rmtree(cls.chrome_dir, ignore_errors=True)
        cls.studio.stop()

    # ---- helpers -------------------------------------------------------------------------

    def wait(self, cond, timeout=60, what="condition"):
        return WebDriverWait(self.d, timeout, poll_frequency=0.05).until(
            lambda d: cond(d), message=what)

    def js(self, script, *args):
        return self.d.execute_script(script, *args)

    def el(self, id_):
        return self.d.find_element(By.ID, id_)

    def shown_frame(self):
        return int(self.d.find_element(By.TAG_NAME, "body").get_attribute("data-frame") or -1)

    def wait_shown(self, n):
        self.wait(lambda d: d.find_element(By.TAG_NAME, "body").get_attribute("data-shown") == str(n),
                  30, "frame %d shown" % n)

    def click_canvas_at(self, x, y):
        """A real click at image pixel (x, y) of the frame canvas."""
        c = self.el("canvas")
        w, h = self.js("return [arguments[0].width, arguments[0].height]", c)
        r = c.rect
        dx = x / w * r["width"] - r["width"] / 2
        dy = y / h * r["height"] - r["height"] / 2
        ActionChains(self.d).move_to_element_with_offset(c, dx, dy).click().perform()

    def go_to_frame(self, n):
        """Like a person: click the timeline near the frame, then step with the frame buttons."""
        t = self.el("timeline")
        frames = self.js("return window.studio.times.length")
        r = t.rect
        dx = (n / (frames - 1)) * (r["width"] - 2) + 1 - r["width"] / 2
        ActionChains(self.d).move_to_element_with_offset(t, dx, 0).click().perform()
        for _ in range(20):
            f = self.shown_frame()
            if f == n:
                break
            self.el("next" if f < n else "prev").click()
        self.assertEqual(self.shown_frame(), n)
        self.wait_shown(n)

    def wait_job(self, kind, timeout=120):
        self.wait(lambda d: (d.find_element(By.TAG_NAME, "body").get_attribute("data-job") or "")
                  .startswith(kind + ":") and ":running:" not in
                  d.find_element(By.TAG_NAME, "body").get_attribute("data-job"), timeout,
                  kind + " ended")
        state = self.el("body" if False else "job-text").text
        self.assertNotIn("FAILED", state, state)
        return state

    def accept_alert(self):
        return self.accept_alert_or_dismiss(True)

    # ---- the session ---------------------------------------------------------------------

    def test_session(self):
        d = self.d
        t0 = time.time()
        def phase(what):
            print("  %5.1f s  %s" % (time.time() - t0, what), flush=True)

        d.get(self.studio.url)
        self.wait(lambda d: d.find_element(By.TAG_NAME, "body").get_attribute("data-ready") == "1",
                  60, "the video ready")
        self.wait_shown(0)
        names, truth = su.read_marker_csv(self.truth)
        times = self.js("return window.studio.times")
        self.assertEqual(len(times), len(truth), "one frame per rendered frame")

        phase("video ready")
        # Registration: the blobs of frame 0, each marker clicked and named from the layout.
        self.el("suggest").click()
        self.wait(lambda d: self.js("return !!window.studio.suggestion"), 30, "the blobs")
        blobs = self.js("return window.studio.suggestion.blobs")
        self.assertGreaterEqual(len(blobs), len(names))
        for k, name in enumerate(names):
            tx, ty = truth[0][2][k]
            b = min(blobs, key=lambda b: (b["x"] - tx) ** 2 + (b["y"] - ty) ** 2)
            self.assertLess(((b["x"] - tx) ** 2 + (b["y"] - ty) ** 2) ** 0.5, 3.0, name)
            self.click_canvas_at(b["x"], b["y"])
            self.wait(lambda d: self.el("namer").is_displayed() and self.el("namer-blob").text == str(blobs.index(b) + 1), 10, "the namer")
            Select(self.el("name-select")).select_by_value(name)
            self.el("name-ok").click()
        self.assertEqual(self.el("suggest-info").get_attribute("data-named"), str(len(names)))
        self.el("accept-bones").click()
        self.assertEqual(len(d.find_elements(By.CSS_SELECTOR, "#bones li")), 10)
        self.wait(lambda d: self.el("preview-info").get_attribute("data-found") == str(len(names)),
                  30, "the live preview finds every marker")
        self.el("save-profile").click()
        profile = os.path.join(self.dir, "take.profile.yaml")
        self.wait(lambda d: os.path.exists(profile), 10, "the profile saved")
        d.save_screenshot(os.path.join(self.shots, "register.png"))
        text = open(profile).read()
        # The profile carries the accepted bones (MarkerProfile::bones, #12).
        self.assertIn("bones:", text)
        self.assertEqual(text.count("["), text.count("]"))
        self.assertEqual(len(self.js("return window.studio.bones")), 10)
        self.assertIn("[head, neck]", text.replace('"', ""))

        phase("registered")
        # Saving again asks first; refusing keeps the file as it was.
        before = open(profile).read()
        os.utime(profile, (0, 0))
        self.el("save-profile").click()
        self.assertIn("exists", self.accept_alert_or_dismiss(False))
        time.sleep(0.3)
        self.assertEqual(os.stat(profile).st_mtime, 0, "refused: not written")
        self.el("save-profile").click()
        self.accept_alert()
        self.wait(lambda d: os.stat(profile).st_mtime > 0, 10, "replaced after yes")
        self.assertEqual(open(profile).read(), before)

        phase("saved twice")
        # Live preview on another frame, then the whole video tracked (seqbuffer's cuts too).
        self.go_to_frame(60)
        self.wait(lambda d: self.js("return window.studio.preview && window.studio.preview.frame") == 60,
                  30, "the preview of frame 60")
        self.el("track").click()
        self.wait_job("track", 120)
        found = float(self.wait(lambda d: self.el("track-info").get_attribute("data-found"), 10,
                                "the tracking result"))
        self.assertGreaterEqual(found, 0.99)

        phase("tracked")
        # Labelling: two ranges from the truth's label runs, marked with the timeline and steps.
        self.el("tab-label-button").click()
        runs = []
        for i, row in enumerate(truth):
            if row[1] != "rest" and (not runs or runs[-1][2] != row[1] or runs[-1][1] != i - 1):
                runs.append([i, i, row[1]])
            elif row[1] != "rest":
                runs[-1][1] = i
        self.assertEqual([r[2] for r in runs], ["M1", "M2", "M3"])
        runs = runs[:2]  # M3 is left unlabelled: the loop below teaches it by a correction
        for first, last, label in runs:
            self.go_to_frame(first)
            self.el("mark-start").click()
            self.go_to_frame(last)
            self.el("mark-end").click()
            self.el("label-input").send_keys(label)
            self.el("add-range").click()
        self.assertEqual(len(d.find_elements(By.CSS_SELECTOR, "#ranges tbody tr")), 2)
        # Playing moves the frames on; pausing shows an exact frame again.
        self.go_to_frame(100)
        self.el("play").click()
        self.wait(lambda d: self.shown_frame() > 105, 20, "playing")
        self.el("play").click()
        paused = self.shown_frame()
        self.wait_shown(paused)
        self.el("save-ranges").click()
        ranges = os.path.join(self.dir, "take.ranges.csv")
        self.wait(lambda d: os.path.exists(ranges), 10, "the ranges saved")
        d.save_screenshot(os.path.join(self.shots, "label.png"))

        phase("labelled")
        # The ranges file: the marked frames' times, end = the next frame's time.
        rows = [l.strip().split(",") for l in open(ranges)
                if l.strip() and not l.startswith("#") and not l.startswith("start")]
        self.assertEqual(len(rows), 2)
        for (first, last, label), row in zip(runs, rows):
            self.assertEqual(float(row[0]), times[first])
            # The last frame of the video ends one frame interval (1/30 s) after it starts.
            self.assertEqual(float(row[1]), times[last + 1] if last + 1 < len(times)
                             else times[last] + 1 / 30)
            self.assertEqual(row[2], label)

        # The profile, checked without the studio: markertrack reads it unchanged.
        tracked = os.path.join(self.dir, "check.csv")
        su.gst(self.dir, "filesrc location=${video} ! decodebin ! videoconvert "
               "! markertrack profile=${profile} ! markerenc ! filesink location=${tracked}",
               video=self.video, profile=profile, tracked=tracked)
        tnames, trows = su.read_marker_csv(tracked)
        self.assertEqual(tnames, names)
        seen = sum(p is not None for r in trows for p in r[2])
        self.assertGreaterEqual(seen / (len(trows) * len(names)), 0.99)
        self.assertEqual(len(trows), len(truth))

        phase("profile checked")
        # Close the loop: train on the two ranges, classify, correct one decision, learn it.
        self.el("tab-classify-button").click()
        self.el("train").click()
        self.wait_job("train", 120)
        self.assertTrue(os.path.exists(os.path.join(self.dir, "take.mimic")))
        phase("trained")
        self.el("classify").click()
        self.wait_job("classify", 120)
        phase("classified")
        decisions = self.js("return window.studio.decisions")
        self.assertEqual(len(decisions), 3, "one decision per performance")
        # M3 was never labelled, so ipca can only have called it M1 or M2: a wrong decision.
        m3 = max(decisions, key=lambda x: x["first"])
        self.assertIn(m3["label"], ("M1", "M2"))
        for dec, (first, last, label) in zip(decisions[:2], runs):
            self.assertEqual(dec["label"], label, "the labelled performances are recognised")
        rows = d.find_elements(By.CSS_SELECTOR, "#decisions tbody tr")
        fix = rows[decisions.index(m3)].find_element(By.CSS_SELECTOR, "input.fix")
        fix.send_keys("M3\n")
        self.el("tab-classify-button").click()  # the input loses focus: its change is taken
        self.wait(lambda d: self.el("learn").is_enabled(), 10, "a correction to learn")
        d.save_screenshot(os.path.join(self.shots, "classify.png"))
        self.el("learn").click()
        self.accept_alert()
        self.wait_job("learn", 180)
        phase("learned")
        classes = {c["label"]: c["n"] for c in
                   self.studio.request("GET", "/api/model?path=take.mimic")[1]["classes"]}
        self.assertEqual(classes, {"M1": 1, "M2": 1, "M3": 1}, "the correction was learned")
        again = self.js("return window.studio.decisions")
        self.assertEqual([x["label"] for x in again], ["M1", "M2", "M3"],
                         "classified again with what was learned")
        d.save_screenshot(os.path.join(self.shots, "learned.png"))
        phase("done")

    def test_the_page_says_when_the_video_cannot_be_read(self):
        """Opening from the page (Open) a file that is not there, then one that is not a video."""
        with open(os.path.join(self.dir, "notes.mp4"), "w") as f:
            f.write("not a video\n" * 40)
        self.d.get(self.studio.url)
        self.wait(lambda d: d.find_element(By.TAG_NAME, "body").get_attribute("data-ready") == "1",
                  60, "the page ready")
        for name, why in (("nothere.mp4", "nothere.mp4: no such file"),
                          ("notes.mp4", "notes.mp4: GStreamer cannot decode it")):
            box = self.el("open-path")
            box.clear()
            box.send_keys(name)
            self.el("open-video").click()
            self.wait(lambda d: d.find_element(By.TAG_NAME, "body").get_attribute("data-ready")
                      == "error" and why in self.el("video-error").text, 30, "the error shown")
            self.assertTrue(self.el("video-error").is_displayed())
            if name == "notes.mp4":
                self.d.save_screenshot(os.path.join(self.shots, "bad-video.png"))
            self.assertIn(why, self.studio.stderr(), "the command says so too")

    def accept_alert_or_dismiss(self, accept):
        a = WebDriverWait(self.d, 10, poll_frequency=0.05).until(EC.alert_is_present(),
                                                                 "a confirmation")
        text = a.text
        a.accept() if accept else a.dismiss()
        return text


if __name__ == "__main__":
    unittest.main(verbosity=2)
