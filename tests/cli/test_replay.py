"""The interactive HTML replay: one self-contained file (no network), the data it carries is the
run's, and, where Debian's chromium is installed, it opens headless without errors."""
import hashlib
import json
import re
import shutil
import subprocess
from html.parser import HTMLParser

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from labkit.model.robot import load
from labkit.sim import replay


def _run(robot="lwr4", n=61):
    r = load(robot)
    t = np.linspace(0.0, 0.6, n)
    q = r.home + np.outer(np.sin(np.pi * t / 0.6), np.linspace(0.4, -0.3, r.dof))
    return r, t, q


class _Tags(HTMLParser):
    def __init__(self):
        super().__init__()
        self.tags, self.scripts, self._in = [], {}, None

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))
        if tag == "script":
            self._in = dict(attrs).get("id") or f"script{len(self.scripts)}"
            self.scripts[self._in] = ""

    def handle_endtag(self, tag):
        if tag == "script":
            self._in = None

    def handle_data(self, data):
        if self._in:
            self.scripts[self._in] += data


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    r, t, q = _run()
    f = tmp_path_factory.mktemp("replay") / "lwr4.html"
    replay.write_html(f, r, t, q, path_xyz=[r.task_point(x) for x in q], caption="lwr4 test run",
                      ref_q=q + 0.02, info={"mean_error": 1.5e-5})
    return r, t, q, f


def test_page_is_self_contained_and_parses(page):
    *_, f = page
    text = f.read_text()
    p = _Tags()
    p.feed(text)
    p.close()
    for tag, attrs in p.tags:  # nothing is loaded from anywhere: no src/href to a file or the network
        assert "src" not in attrs and not (tag == "link" and "href" in attrs), (tag, attrs)
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", text)
    assert {"three-src", "orbit-src", "labkit-data"} <= set(p.scripts)
    assert hashlib.sha256(p.scripts["three-src"].encode()).hexdigest() == replay.VENDORED[
        f"three-{replay.THREE_VERSION}.module.min.js"]
    assert "import(" in text and "OrbitControls" in p.scripts["orbit-src"]


def test_page_carries_the_run(page):
    r, t, q, f = page
    p = _Tags()
    p.feed(f.read_text())
    d = json.loads(p.scripts["labkit-data"])
    n = int(np.ceil(0.6 * replay.RATE)) + 1
    assert len(d["t"]) == len(d["frames"]) == len(d["ghost"]) == len(d["trace"]) == n
    assert d["t"][0] == 0.0 and d["t"][-1] == pytest.approx(0.6)
    assert d["caption"] == "lwr4 test run" and d["info"] == {"mean_error": 1.5e-5}
    # the trace is the task point of the run at the recorded times
    k = n // 2
    qk = np.array([np.interp(d["t"][k], t, q[:, j]) for j in range(r.dof)])
    assert np.allclose(d["trace"][k], r.task_point(qk), atol=1e-6)
    # and the flange sphere, posed from the recorded link frame, sits on it
    links = d["links"]
    flange = [v for v in d["visuals"] if v["kind"] == "sphere" and v["link"] == links[-1]][0]
    pose = np.array(d["frames"][k][7 * (len(links) - 1): 7 * len(links)])
    world = pose[:3] + Rotation.from_quat(pose[3:]).apply(flange["pos"])
    assert np.allclose(world, r.task_point(qk), atol=1e-5)


def test_cylinders_join_the_joint_origins():
    """A DH link's cylinder (labkit.model.urdfgen) runs between consecutive joint origins: its world
    centre, from the recorded pose, is their midpoint (an independent check of the pose convention)."""
    r, t, q = _run("planar3r", n=5)
    d = replay.record(r, t, q)
    links = d["links"]
    import pinocchio as pin

    qk = np.array([np.interp(d["t"][2], t, q[:, j]) for j in range(r.dof)])
    pin.forwardKinematics(r.model, r.data, qk)
    origins = [r.data.oMi[i].translation.copy() for i in range(1, r.model.njoints)] + [r.task_point(qk)]
    cyl = [v for v in d["visuals"] if v["kind"] == "cylinder" and v["link"] >= 0]  # not the base's
    assert len(cyl) == 3
    for i, v in enumerate(cyl):
        li = links.index(v["link"])
        pose = np.array(d["frames"][2][7 * li: 7 * li + 7])
        c = pose[:3] + Rotation.from_quat(pose[3:]).apply(v["pos"])
        assert np.allclose(c, (origins[i] + origins[i + 1]) / 2, atol=1e-5), i


def test_vendored_three_is_the_pinned_release():
    for name in replay.VENDORED:
        assert replay.vendored(name)
    assert replay.THREE_VERSION == "0.160.1" and "The MIT License" in replay.vendored("LICENSE-three.txt")


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed (apt-get install -y chromium): "
                                             "the replay is not opened in a browser")
def test_replay_opens_in_headless_chromium_without_errors(page, tmp_path):
    *_, f = page
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
           "--use-angle=swiftshader", "--disable-background-networking", "--disable-component-update",
           "--disable-sync", "--no-first-run", f"--user-data-dir={tmp_path / 'profile'}",
           "--enable-logging=stderr", "--v=0", "--virtual-time-budget=8000", "--dump-dom", f.as_uri()]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    dom = r.stdout
    n = int(np.ceil(0.6 * replay.RATE)) + 1
    assert f'data-labkit-ready="frames:{n}"' in dom, (dom[-2000:], r.stderr[-3000:])
    assert "data-labkit-errors" not in dom, re.findall(r'data-labkit-errors="[^"]*"', dom)
    console = [ln for ln in r.stderr.splitlines() if "CONSOLE" in ln and "GL Driver Message" not in ln]
    assert not [ln for ln in console if "Uncaught" in ln or "Error" in ln], console


def test_page_opens_at_real_speed_as_the_lab_book_says(page):
    """The lab book: 'played at its real speed (use the speed menu to slow it down)'."""
    *_, f = page
    speeds = re.search(r'<select id="speed">(.*?)</select>', f.read_text(), re.S).group(1)
    assert re.findall(r"<option selected>([\d.]+)</option>", speeds) == ["1"]
