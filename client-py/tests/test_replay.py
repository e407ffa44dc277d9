"""The browser replay (`pmtg_client.replay`, the page `pmtg-ars eval --html`
writes too): built from a recorded episode, and opened in headless Chromium
(Debian's `chromium`): it loads with no console error, shows the robot, and
two times give two different pictures."""
from __future__ import annotations

import os
import shutil
import subprocess

import numpy as np
import pytest

import pmtg_client
from pmtg_client import replay


@pytest.fixture(scope="module")
def episode(target):
    env = pmtg_client.make("minitaur", target=target, info_body_poses=True, episode_seconds=3.0)
    keys, rows = replay.record(env, lambda o: np.zeros(env.action_space.shape, np.float32), seed=0)
    dt = env.pmtg_spec.control_dt
    env.close()
    return keys, rows, dt


def test_the_page_inlines_everything_and_refuses_a_trace_without_poses(episode, tmp_path):
    keys, rows, dt = episode
    assert rows.shape == (300, len(keys))
    html = replay.page(keys, rows, dt, title="a <walk>")
    assert "a &lt;walk&gt;" in html and 'const t="170"' in html and "__DATA__" not in html
    assert "http://" not in html.split("<script", 1)[0] and "<script src" not in html
    with pytest.raises(ValueError, match="info_body_poses=True"):
        replay.page(keys[:10], rows[:, :10], dt)
    # The trace.csv route (pmtg-ars eval writes step,KEY,...).
    csv = tmp_path / "trace.csv"
    csv.write_text("step," + ",".join(keys) + "\n" + "".join(
        f"{k + 1}," + ",".join(repr(float(v)) for v in row) + "\n" for k, row in enumerate(rows)))
    k2, r2 = replay.read_trace_csv(csv)
    assert k2 == keys
    np.testing.assert_array_equal(r2, rows)


def chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        if os.environ.get("PMTG_REQUIRE_CHROMIUM") == "1":
            pytest.fail("PMTG_REQUIRE_CHROMIUM=1 but no chromium on PATH (apt-get install chromium)")
        pytest.skip("no chromium on PATH (Debian: apt-get install chromium)")
    return exe


def headless(exe: str, *args: str) -> subprocess.CompletedProcess:
    # WebGL without a GPU: SwiftShader, in software.
    return subprocess.run([exe, "--headless", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                           "--window-size=840,1000", "--virtual-time-budget=4000", *args],
                          capture_output=True, text=True, timeout=120, check=True)


def test_the_replay_loads_without_errors_and_shows_the_robot_moving(episode, tmp_path):
    from PIL import Image

    exe = chromium()
    keys, rows, dt = episode
    page = replay.write_html(tmp_path / "replay.html", keys, rows, dt, title="zero-action walk")
    dom = headless(exe, "--dump-dom", f"file://{page}#t=0.5").stdout
    body = dom.split("<body", 1)[1].split(">", 1)[0]
    assert 'data-status="ready"' in body, body
    assert "data-errors" not in body, body
    shots = []
    for t in (0.5, 2.5):
        png = tmp_path / f"t{t}.png"
        headless(exe, f"--screenshot={png}", f"file://{page}#t={t}")
        shots.append(np.asarray(Image.open(png).convert("RGB")).astype(int))
    view = [s[60:500, 15:810] for s in shots]  # the 3D view (800 x 450 at the top)
    for v in view:
        r, g, b = v[..., 0], v[..., 1], v[..., 2]
        upper_links = ((r > 140) & (g < 110) & (b < 90)).sum()  # orange-red
        lower_links = ((b > 130) & (r < 100) & (g < 150)).sum()  # blue
        assert upper_links > 100 and lower_links > 100, (upper_links, lower_links)
    assert np.abs(view[0] - view[1]).mean() > 1.0, "the two times show the same picture"
