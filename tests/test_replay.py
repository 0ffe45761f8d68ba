"""The Meshcat replay (replay.html) of a short run really draws the knee: opened in headless
Chromium, its screenshot shows bone-coloured pixels on the white background, not a blank page.

Needs the Debian package ``chromium`` (/usr/bin/chromium); skipped with a reason if absent."""

import os
import shutil
import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest

from knee_drake.app import runs
from knee_drake.experiments import passive_flexion
from knee_drake.app.scenarios import SCENARIOS_DIR, load_scenario

CHROMIUM = Path("/usr/bin/chromium")
if not CHROMIUM.exists() and shutil.which("chromium"):
    CHROMIUM = Path(shutil.which("chromium"))

pytestmark = pytest.mark.skipif(not CHROMIUM.exists(),
                                reason="headless Chromium not installed (/usr/bin/chromium; "
                                       "Debian: apt-get install -y chromium)")

WIDTH, HEIGHT = 800, 600


@pytest.fixture(scope="module")
def replay_run(tmp_path_factory):
    scenario = load_scenario(SCENARIOS_DIR / "passive_flexion.yaml",
                             ["passive_flexion.duration_s=0.5", "passive_flexion.settle_time_s=0.2",
                              "output.meshcat_html=true", "output.plots=false"])
    result = passive_flexion.run(scenario)
    out = runs.write_run(scenario, result, tmp_path_factory.mktemp("replay") / "run")
    return out


FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         f"--window-size={WIDTH},{HEIGHT}"]


def _chromium(args, timeout_s) -> tuple[int | None, str]:
    """Run chromium in its own process group; on timeout kill the whole group (renderer, GPU
    and zygote processes too). Returns (exit code or None on timeout, stderr tail)."""
    proc = subprocess.Popen([str(CHROMIUM), *args], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    try:
        _, err = proc.communicate(timeout=timeout_s)
        return proc.returncode, err[-2000:]
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        return None, ""


def screenshot(html: Path, png: Path, profile_base: Path, budget_ms: int = 5000) -> np.ndarray:
    """Screenshot of ``html``. First with ``--virtual-time-budget`` (deterministic); Chromium 156
    headless sometimes never finishes the virtual-time budget on a WebGL page that animates
    (measured here: ~1 run in 2 hangs under load), so on a hang retry with a real-time
    ``--timeout`` (the page's scene is loaded inline, a few seconds suffice)."""
    attempts = [(f"--virtual-time-budget={budget_ms}", 30), (f"--timeout={budget_ms + 3000}", 60),
                (f"--timeout={2 * budget_ms + 5000}", 90)]
    log = []
    for i, (wait_flag, limit) in enumerate(attempts):
        if png.exists():
            png.unlink()
        profile = profile_base / f"profile{i}"
        code, err = _chromium([*FLAGS, f"--user-data-dir={profile}", f"--screenshot={png}", wait_flag,
                               html.resolve().as_uri()], limit)
        log.append(f"{wait_flag}: {'timed out after %d s' % limit if code is None else 'exit %d' % code}")
        if code is not None and png.is_file() and png.stat().st_size > 0:
            break
    assert png.is_file(), "chromium wrote no screenshot: " + "; ".join(log) + f"\n{err}"
    from PIL import Image

    return np.asarray(Image.open(png).convert("RGB")).astype(int)


def test_replay_html_is_self_contained(replay_run):
    html = (replay_run / "replay.html").read_text(encoding="utf-8")
    assert len(html) > 100_000  # the meshcat bundle and the recorded scene are inlined
    assert "meshcat" in html.lower()
    # offline: no script or stylesheet fetched from the network
    assert "<script src=\"http" not in html and "<link href=\"http" not in html


def test_replay_screenshot_shows_the_knee(replay_run, tmp_path):
    img = screenshot(replay_run / "replay.html", tmp_path / "replay.png", tmp_path)
    assert img.shape == (HEIGHT, WIDTH, 3)
    # Ignore the "Open Controls" bar (top right).
    scene = img[30:, :, :]
    r, g, b = scene[..., 0], scene[..., 1], scene[..., 2]
    background = (scene >= 250).all(axis=-1)
    drawn = 1.0 - background.mean()
    colours = len(np.unique(scene.reshape(-1, 3), axis=0))
    # Bone (Lenhart meshes, off-white): light, warm grey, r >= g >= b, shaded.
    bone = (r > 150) & (r < 250) & (r >= g) & (g >= b) & (r - b > 5) & (r - b < 40)
    assert drawn > 0.01, f"replay looks blank: only {drawn:.2%} of the pixels differ from the background"
    assert colours > 100, f"only {colours} distinct colours: no shaded 3-D scene"
    assert bone.mean() > 0.005, f"no bone-coloured pixels ({bone.mean():.3%})"
    # The knee is framed by the default camera: the drawn pixels sit around the centre.
    rows, cols = np.nonzero(~background)
    assert 0.2 * WIDTH < cols.mean() < 0.8 * WIDTH and 0.15 * HEIGHT < rows.mean() < 0.85 * HEIGHT


@pytest.fixture(scope="module")
def cartilage_replay_run(tmp_path_factory):
    """A short replay of the cartilage knee (the whole femur bone and the cartilage as visuals)."""
    scenario = load_scenario(SCENARIOS_DIR / "passive_flexion_jam_protocol.yaml",
                             ["passive_flexion.target_flexion_deg=2", "passive_flexion.sweep_rate_deg_per_s=40",
                              "passive_flexion.settle_time_s=0.1", "output.meshcat_html=true", "output.plots=false"])
    result = passive_flexion.run(scenario)
    return runs.write_run(scenario, result, tmp_path_factory.mktemp("replay_cartilage") / "run")


def test_cartilage_replay_screenshot_shows_the_bone(cartilage_replay_run, tmp_path):
    img = screenshot(cartilage_replay_run / "replay.html", tmp_path / "replay.png", tmp_path)
    scene = img[30:, :, :]
    r, g, b = scene[..., 0], scene[..., 1], scene[..., 2]
    bone = (r > 150) & (r < 250) & (r >= g) & (g >= b) & (r - b > 5) & (r - b < 40)
    assert bone.mean() > 0.005, f"no bone-coloured pixels ({bone.mean():.3%})"
