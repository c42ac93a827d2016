"""The run animation: frame timing, MP4 output, GIF fallback, sonar cones, round robots."""

from __future__ import annotations

import dataclasses
import re
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from formation_control.model import RobotParams, preset
from formation_control.scenario.experiments import entity
from formation_control.sim.setup import Setup
from formation_control.sim.simulator import SimResult, simulate
from formation_control.viz.animate import animate, frame_times, render_frame

imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
Image = pytest.importorskip("PIL.Image")

DPI = 50  # small frames keep the tests fast


@pytest.fixture(scope="module")
def run() -> tuple[Setup, SimResult]:
    setup = dataclasses.replace(entity(), duration=4.0)
    return setup, simulate(setup, preset("default"), 0)


@pytest.fixture
def timed(make_result: Callable[..., SimResult]) -> Callable[..., SimResult]:
    """A result of n samples at step dt (s) with one robot at rest: only its time axis counts."""
    return lambda n, dt=0.05: make_result(np.zeros((n, 1, 2)), dt=dt)


def _decode(path: Path, width: int, height: int) -> np.ndarray:
    """(F, height, width, 3) RGB frames of a video, decoded by imageio-ffmpeg's binary.

    (Not ``imageio_ffmpeg.read_frames``: it leaves its pipes open once ffmpeg has exited,
    which ``-W error`` turns into a failure.)"""
    cmd = [imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-i", str(path)]
    cmd += ["-f", "rawvideo", "-pix_fmt", "rgb24", "-"]
    raw = subprocess.run(cmd, capture_output=True, check=True).stdout
    return np.frombuffer(raw, dtype=np.uint8).reshape(-1, height, width, 3)


def _orange(img: np.ndarray) -> int:
    """Pixels much redder than blue (the sonar echo colour, the orange robot)."""
    return int(np.count_nonzero(img[..., 0].astype(int) - img[..., 2] > 40))


def _with_sonar(result: SimResult, echo: float = 0.6) -> SimResult:
    """Synthetic readings of an 8-sonar ring: the front beam sees something at ``echo`` m,
    every other beam reads its maximum range (2 m)."""
    n_t, n = result.theta.shape
    ranges = np.full((n_t, n, 8), 2.0)
    ranges[:, :, 0] = echo
    angles = 2.0 * np.pi * np.arange(8) / 8
    return dataclasses.replace(result, sonar_ranges=ranges, sonar_angles=angles)


# ------------------------------------------------------------------------- frame times


def test_frame_times_full_entity_run(timed: Callable[..., SimResult]) -> None:
    ks = frame_times(timed(1601), fps=20, speed=4.0)  # 80 s at dt = 0.05 s
    assert ks.shape == (401,)
    np.testing.assert_array_equal(ks, np.arange(401) * 4)


def test_frame_times_nearest_sample_and_cap(timed: Callable[..., SimResult]) -> None:
    r = timed(101, dt=0.1)  # 10 s
    ks = frame_times(r, fps=10, speed=3.0)  # every 0.3 s: floor(10 * 10 / 3) + 1 = 34 frames
    assert ks.shape == (34,)
    np.testing.assert_array_equal(ks, np.rint(np.arange(34) * 3.0).astype(int))
    assert frame_times(r, fps=10, speed=3.0, max_frames=5).tolist() == [0, 3, 6, 9, 12]
    slow = frame_times(r, fps=20, speed=0.5)  # 0.025 s per frame: samples repeat
    assert slow.shape == (401,) and slow[-1] == 100 and np.all(np.diff(slow) >= 0)
    assert frame_times(timed(1), fps=20, speed=4.0).tolist() == [0]


@pytest.mark.parametrize(
    ("fps", "speed", "max_frames"), [(0, 4.0, None), (20, 0.0, None), (20, 4.0, 0)]
)
def test_frame_times_rejects_bad_timing(
    timed: Callable[..., SimResult], fps: int, speed: float, max_frames: int | None
) -> None:
    with pytest.raises(ValueError):
        frame_times(timed(10), fps, speed, max_frames)


# ------------------------------------------------------------------------------- video


def test_mp4_is_written_and_decodable(run: tuple[Setup, SimResult], tmp_path: Path) -> None:
    setup, result = run
    out = animate(setup, result, tmp_path / "entity.mp4", dpi=DPI)
    assert out == tmp_path / "entity.mp4"
    assert out.is_file() and out.stat().st_size > 0
    assert not (tmp_path / "entity.gif").exists()
    expected = 4 * 20 // 4 + 1  # 4 s at fps 20, speed 4
    n_frames, secs = imageio_ffmpeg.count_frames_and_secs(str(out))
    assert n_frames == expected
    assert secs == pytest.approx(expected / 20, abs=0.06)

    h, w, _ = render_frame(setup, result, 0, dpi=DPI).shape
    assert w % 16 == 0 and h % 16 == 0 and w > h
    frames = _decode(out, w, h)
    assert frames.shape == (expected, h, w, 3)
    first, last = frames[0], frames[-1]
    assert first.mean() > 200  # mostly white background
    assert np.abs(first.astype(int) - last.astype(int)).mean() > 0.1  # things moved
    # The video shows what render_frame draws (up to the lossy compression).
    k_last = int(frame_times(result, 20, 4.0)[-1])
    still = render_frame(setup, result, k_last, dpi=DPI).astype(int)
    assert np.abs(last.astype(int) - still).mean() < 3.0


def test_max_frames_caps_the_video(run: tuple[Setup, SimResult], tmp_path: Path) -> None:
    setup, result = run
    out = animate(setup, result, tmp_path / "short.mp4", dpi=DPI, max_frames=4)
    assert imageio_ffmpeg.count_frames_and_secs(str(out))[0] == 4


def test_gif_fallback_without_imageio_ffmpeg(
    run: tuple[Setup, SimResult], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    setup, result = run
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import -> ImportError
    with pytest.warns(RuntimeWarning, match="GIF"):
        out = animate(setup, result, tmp_path / "entity.mp4", dpi=DPI, speed=8.0)
    assert out == tmp_path / "entity.gif"
    assert not (tmp_path / "entity.mp4").exists()
    with Image.open(out) as im:
        assert im.n_frames == 4 * 20 // 8 + 1
        assert im.size[0] > im.size[1]


@pytest.mark.parametrize("exe", ["/nonexistent/ffmpeg", sys.executable])
def test_gif_fallback_when_ffmpeg_fails(
    run: tuple[Setup, SimResult], tmp_path: Path, monkeypatch: pytest.MonkeyPatch, exe: str
) -> None:
    """A binary that cannot start, or that exits with an error (python rejects ffmpeg's
    arguments), both leave a GIF and no partial MP4."""
    setup, result = run
    monkeypatch.setattr(imageio_ffmpeg, "get_ffmpeg_exe", lambda: exe)
    with pytest.warns(RuntimeWarning, match=re.escape(str(tmp_path / "x.gif"))):
        out = animate(setup, result, tmp_path / "x.mp4", dpi=DPI, max_frames=3)
    assert out.suffix == ".gif" and not (tmp_path / "x.mp4").exists()
    with Image.open(out) as im:
        assert im.n_frames == 3


def test_gif_path_writes_a_gif_directly(run: tuple[Setup, SimResult], tmp_path: Path) -> None:
    setup, result = run
    out = animate(setup, result, tmp_path / "clip.gif", dpi=DPI, max_frames=3)
    assert out == tmp_path / "clip.gif"
    with Image.open(out) as im:
        assert im.n_frames == 3


# ------------------------------------------------------------------------------ frames


def test_sonar_cones_are_drawn(run: tuple[Setup, SimResult], tmp_path: Path) -> None:
    setup, result = run
    k = result.t.shape[0] // 2
    plain = render_frame(setup, result, k, dpi=DPI)
    sonar = _with_sonar(result)
    with_cones = render_frame(setup, sonar, k, dpi=DPI)
    assert with_cones.shape == plain.shape
    assert np.any(with_cones != plain)
    # The echo cones are orange: more strongly red-over-blue pixels than without sonar.
    assert _orange(with_cones) > _orange(plain)
    nearer = render_frame(setup, _with_sonar(result, echo=0.3), k, dpi=DPI)
    assert np.any(nearer != with_cones)  # the wedge follows the reading
    out = animate(setup, sonar, tmp_path / "sonar.mp4", dpi=DPI, max_frames=3)
    assert imageio_ffmpeg.count_frames_and_secs(str(out))[0] == 3


def test_round_robots_render(run: tuple[Setup, SimResult], tmp_path: Path) -> None:
    setup, result = run
    round_setup = dataclasses.replace(setup, robot=RobotParams.circle(0.15))
    k = result.t.shape[0] - 1
    square = render_frame(setup, result, k, dpi=DPI)
    circle = render_frame(round_setup, result, k, dpi=DPI)
    assert circle.ndim == 3 and circle.shape[2] == 3
    # A smaller footprint: less robot colour in the frame (the window may differ too).
    assert _orange(circle) < _orange(square)
    out = animate(round_setup, result, tmp_path / "round.mp4", dpi=DPI, max_frames=3)
    assert imageio_ffmpeg.count_frames_and_secs(str(out))[0] == 3


def test_render_frame_rejects_bad_input(run: tuple[Setup, SimResult]) -> None:
    setup, result = run
    with pytest.raises(IndexError):
        render_frame(setup, result, result.t.shape[0])
    with pytest.raises(ValueError):
        render_frame(setup, result, 0, dpi=0)


# --------------------------------------------------------------------------- layering


def test_only_the_cli_imports_the_renderer() -> None:
    """The simulator and the core never import the animation (nor matplotlib through it)."""
    pkg = Path(__file__).resolve().parents[1] / "src" / "formation_control"
    offenders = []
    for path in pkg.rglob("*.py"):
        rel = path.relative_to(pkg)
        if rel.parts[0] in ("viz", "cli"):
            continue
        if re.search(r"\bviz\b.*\banimate\b|\banimate\b.*\bviz\b", path.read_text()):
            offenders.append(str(rel))
    assert offenders == []
