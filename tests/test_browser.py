"""The exported viewer in a real browser: headless Chromium loads it, builds the scene and animates.

Needs ``/usr/bin/chromium`` (Debian: ``apt-get install -y chromium chromium-driver``);
skipped with the reason otherwise. Runs offline: the page is a ``file://`` URL and
Chromium's background networking is off.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from physdyn.body import Humanoid
from physdyn.skeleton import JOINT_NAMES

CHROMIUM = Path("/usr/bin/chromium")

pytestmark = pytest.mark.skipif(
    not CHROMIUM.exists(),
    reason="headless browser test needs /usr/bin/chromium "
    "(apt-get install -y chromium chromium-driver)",
)

# Test-only probe appended to a copy of the page: after the viewer has run the
# embedded commands it reads the scene tree and the animator, plays to t = 0.5 s
# and reports through document.title (visible in --dump-dom).
PROBE = """<script>
setTimeout(function () {
  var r = {};
  try {
    var tree = viewer.scene_tree.find(["meshcat", "physdyn", "body"]);
    r.segments = Object.keys(tree.children).length;
    r.commands = document.body.getAttribute("data-physdyn-commands");
    r.actions = viewer.animator.actions.length;
    r.duration = viewer.animator.duration;
    var knee = viewer.scene_tree.find(["meshcat", "physdyn", "body", "left_knee"]).object;
    r.z0 = knee.position.z;
    viewer.animator.play();
    viewer.animator.seek(0.5);
    r.z1 = knee.position.z;
    r.canvas = document.querySelectorAll("canvas").length;
    r.webgl = !!viewer.renderer.getContext();
  } catch (e) { r.error = String(e); }
  document.title = "PHYSDYN-PROBE " + JSON.stringify(r) + " END";
}, 300);
</script>
</body>"""


def chromium(url: str, tmp: Path, *extra: str, timeout: float = 90.0) -> str:
    profile = tmp / f"profile-{len(list(tmp.glob('profile-*')))}"
    cmd = [
        str(CHROMIUM),
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        "--disable-quic",
        "--enable-unsafe-swiftshader",
        f"--user-data-dir={profile}",
        "--window-size=1024,768",
        "--virtual-time-budget=5000",
        *extra,
        url,
    ]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    finally:
        shutil.rmtree(profile, ignore_errors=True)
    return proc.stdout


def walking(body: Humanoid, T: int = 40, fps: float = 30.0) -> tuple[np.ndarray, np.ndarray]:
    q = np.tile(body.rest_q(), (T, 1))
    t = np.arange(T) / fps
    q[:, 2] += 0.8 * t
    for side, ang in (("left", 0.3), ("right", -0.3)):
        hip = body.q_slices[JOINT_NAMES.index(f"{side}_hip")]
        q[:, hip] = Rotation.from_rotvec(np.outer(ang * np.sin(2 * np.pi * t), [1, 0, 0])).as_quat()
        sh = body.q_slices[JOINT_NAMES.index(f"{side}_shoulder")]
        q[:, sh] = Rotation.from_rotvec([0, 0, (-1 if side == "left" else 1) * 1.2]).as_quat()
    forces = np.zeros((T, 4, 3))
    forces[:, :, 1] = body.total_mass * 9.81 / 4
    return q, forces


def test_viewer_renders_in_headless_chromium(tmp_path: Path) -> None:
    from matplotlib.image import imread

    from physdyn import viz
    from physdyn.scene import Scene

    body = Humanoid.default()
    q, forces = walking(body)
    ref = q.copy()
    ref[:, 0] += 0.25
    html = viz.export_html(
        q,
        30.0,
        body,
        tmp_path / "viewer.html",
        Scene.stairs(origin=(0.0, 0.0, 1.6)),
        contact_forces=forces,
        contact_labels=np.ones((len(q), 4)),
        overlays=[viz.Overlay("reference", ref)],
    )

    probe = tmp_path / "probe.html"
    probe.write_text(html.read_text().replace("</body>", PROBE, 1))
    dom = chromium(probe.as_uri(), tmp_path, "--dump-dom")
    m = re.search(r"PHYSDYN-PROBE (\{.*?\}) END", dom)
    assert m, f"probe did not report; DOM starts {dom[:300]!r}"
    import json

    r = json.loads(m.group(1))
    assert "error" not in r, r
    n_cmd, total = (int(x) for x in r["commands"].split("/"))
    assert n_cmd == total > 100
    assert r["segments"] == len(body.segments)
    assert r["actions"] >= 2 * len(body.segments) + 4 * 3
    assert r["duration"] == pytest.approx((len(q) - 1) / 30.0, rel=1e-3)
    assert r["canvas"] >= 1 and r["webgl"]
    assert r["z1"] - r["z0"] == pytest.approx(0.8 * 0.5, abs=0.02)  # the knee walked 0.4 m

    shot = tmp_path / "viewer.png"
    chromium(html.as_uri(), tmp_path, f"--screenshot={shot}")
    print(f"screenshot: {shot}")
    assert shot.is_file()
    img = imread(shot)[..., :3]
    assert img.shape[:2] == (768, 1024)
    assert img.std() > 0.05, "blank screenshot"
    # the orange body is in the picture (body colour 0xE8823A)
    orange = (
        (img[..., 0] > 0.75) & (img[..., 1] > 0.35) & (img[..., 1] < 0.65) & (img[..., 2] < 0.4)
    )
    assert orange.sum() > 2000, f"body hardly visible ({orange.sum()} orange pixels)"
