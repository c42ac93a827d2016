"""Animation of one recorded run: an MP4 (H.264) video, or a GIF when no encoder is present.

Every frame shows the robots as oriented footprints with a heading tick, their slots (x),
the formation outline per group (dashed), the neighbour links (thin lines between robots
closer than ``P``), the obstacles (filled), the sonar cones when the run recorded sonar
readings, short trailing tracks and the simulated time.  The axis limits are fixed and
cover the whole run, with equal aspect.

This is a presentation layer only: nothing in ``sim/`` or the core imports it (the CLI
imports it when ``--animate`` is asked).  It draws on a :class:`matplotlib.figure.Figure`
with a ``FigureCanvasAgg`` (no pyplot state, no display).  The static content (axes,
obstacles) is rendered once; each frame restores that background and redraws only the
moving artists, whose data are updated in place (blitting), and the raw RGBA buffer is
piped to the ``ffmpeg`` binary shipped by ``imageio-ffmpeg``.

Units: lengths in metres, times in seconds, angles in radians unless stated otherwise.
"""

from __future__ import annotations

import math
import subprocess
import tempfile
import warnings
from collections.abc import Iterator
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from formation_control.outputs import atomic
from formation_control.sim.setup import Setup
from formation_control.sim.simulator import SimResult
from formation_control.viz.frames import (
    FrameRenderer,
)

Array = NDArray[np.float64]

__all__ = ["EncoderUnavailable", "animate", "frame_times", "render_frame"]


class EncoderUnavailable(RuntimeError):
    """No usable H.264 encoder: ``imageio_ffmpeg`` is missing or ``ffmpeg`` failed."""


# ----------------------------------------------------------------------------- timing


def _check_timing(fps: int, speed: float, max_frames: int | None) -> None:
    if not fps > 0:
        raise ValueError(f"fps must be > 0, got {fps}")
    if not (speed > 0 and math.isfinite(speed)):
        raise ValueError(f"speed must be a finite number > 0, got {speed}")
    if max_frames is not None and max_frames < 1:
        raise ValueError(f"max_frames must be >= 1 or None, got {max_frames}")


def frame_times(
    result: SimResult, fps: int, speed: float, max_frames: int | None = None
) -> NDArray[np.intp]:
    """Sample indices (into ``result.t``) of the frames of an animation.

    Frame ``f`` shows simulated time ``t_0 + f * speed / fps`` s, drawn from the nearest
    recorded sample; ``speed`` is simulated seconds per second of video and ``fps`` frames
    per second of video.  There are ``floor(duration * fps / speed) + 1`` frames (duration
    ``t[-1] - t[0]`` s), the first ``max_frames`` of them when that is smaller (the video
    then stops early rather than playing faster).  An empty run has no frames.
    """
    _check_timing(fps, speed, max_frames)
    t = np.asarray(result.t, dtype=np.float64)
    if t.size == 0:
        return np.zeros(0, dtype=np.intp)
    duration = float(t[-1] - t[0])
    count = int(math.floor(duration * fps / speed + 1e-9)) + 1
    if max_frames is not None:
        count = min(count, max_frames)
    if t.size == 1:
        return np.zeros(count, dtype=np.intp)
    times = t[0] + np.arange(count, dtype=np.float64) * (speed / fps)
    right = np.clip(np.searchsorted(t, times), 1, t.size - 1)
    left = right - 1
    nearer_left = (times - t[left]) <= (t[right] - times)
    return np.where(nearer_left, left, right).astype(np.intp)


# --------------------------------------------------------------------------- renderer


def _ffmpeg() -> str:
    """Path of the ffmpeg binary shipped by (or configured for) imageio-ffmpeg."""
    try:
        import imageio_ffmpeg
    except ImportError as err:
        raise EncoderUnavailable("imageio-ffmpeg is not installed") from err
    try:
        return str(imageio_ffmpeg.get_ffmpeg_exe())
    except Exception as err:
        raise EncoderUnavailable(f"no ffmpeg binary: {err}") from err


def _write_mp4(frames: Iterator[memoryview], size: tuple[int, int], fps: int, out: Path) -> None:
    cmd = [_ffmpeg(), "-y", "-hide_banner", "-loglevel", "error",
           "-f", "rawvideo", "-pix_fmt", "rgba", "-s", f"{size[0]}x{size[1]}", "-r", str(fps),
           "-i", "-", "-an", "-c:v", "libx264", "-pix_fmt", "yuv420p",
           "-preset", "fast", "-crf", "20", "-tune", "animation",
           "-movflags", "+faststart", "-f", "mp4", str(out)]  # fmt: skip
    with tempfile.TemporaryFile() as log:
        try:
            proc = subprocess.Popen(
                cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=log
            )
        except OSError as err:
            raise EncoderUnavailable(f"cannot start ffmpeg: {err}") from err
        assert proc.stdin is not None
        failed = False
        try:
            for frame in frames:
                proc.stdin.write(frame)
        except (BrokenPipeError, ConnectionResetError):
            failed = True
        except BaseException:
            proc.kill()
            proc.wait()
            raise
        finally:
            try:
                proc.stdin.close()
            except OSError:
                failed = True
        code = proc.wait()
        if failed or code != 0:
            log.seek(0)
            detail = log.read().decode(errors="replace").strip()[-500:]
            raise EncoderUnavailable(f"ffmpeg failed (exit {code}): {detail or 'no output'}")


def _write_gif(renderer: FrameRenderer, ks: NDArray[np.intp], fps: int, out: Path) -> None:
    from PIL import Image

    # One palette for the whole clip, from the first, middle and last frames.
    probe = [int(ks[0]), int(ks[len(ks) // 2]), int(ks[-1])]
    palette = Image.fromarray(np.vstack([renderer.frame_array(k) for k in probe])).quantize(
        colors=255, method=Image.Quantize.MEDIANCUT
    )

    def frames() -> Iterator[Image.Image]:
        for k in ks[1:]:
            yield Image.fromarray(renderer.frame_array(int(k))).quantize(
                palette=palette, dither=Image.Dither.NONE
            )

    first = Image.fromarray(renderer.frame_array(int(ks[0]))).quantize(
        palette=palette, dither=Image.Dither.NONE
    )
    first.save(
        out,
        format="GIF",
        save_all=True,
        append_images=frames(),
        duration=max(20, round(1000 / fps)),
        loop=0,
        disposal=1,
    )


# ------------------------------------------------------------------------------- entry


def render_frame(
    setup: Setup,
    result: SimResult,
    k: int,
    *,
    speed: float = 4.0,
    P: float = 2.1,
    dpi: int = 100,
) -> NDArray[np.uint8]:
    """One frame of :func:`animate` at sample ``k`` as an (height, width, 3) RGB array.

    ``speed`` (simulated s per s of video) sets the title and the trail length
    (``TRAIL_VIDEO_S * speed`` simulated s); ``P`` (m) and ``dpi`` as in :func:`animate`.
    """
    n_t = result.t.shape[0]
    if not -n_t <= k < n_t:
        raise IndexError(f"sample {k} out of range for a run of {n_t} samples")
    _check_timing(1, speed, None)
    return FrameRenderer(setup, result, P, dpi, speed).frame_array(k % n_t)


def animate(
    setup: Setup,
    result: SimResult,
    path: str | Path,
    *,
    fps: int = 20,
    speed: float = 4.0,
    P: float = 2.1,
    dpi: int = 100,
    max_frames: int | None = None,
) -> Path:
    """Render the run ``result`` of ``setup`` as a video; returns the path written.

    Parameters
    ----------
    path : output file.  Written as an H.264 MP4 (``ffmpeg`` from ``imageio-ffmpeg``);
        when that is not installed or ``ffmpeg`` fails, a GIF with the same stem and the
        suffix ``.gif`` is written instead (with a ``RuntimeWarning``).  A ``.gif`` path
        writes a GIF directly.
    fps : frames per second of video.
    speed : simulated seconds per second of video (4 = four times real time); the frames
        sample the run every ``speed / fps`` s (see :func:`frame_times`).
    P : neighbour threshold, m: robots closer than this are linked by a thin line
        (the controller's ``ControllerParams.P``).
    dpi : pixels per inch; the figure is about 12.8 in wide for a wide run, so the
        default gives ~1280 px wide frames (sizes are rounded up to multiples of 16 px).
    max_frames : keep only the first ``max_frames`` frames (None: all of them).
    """
    ks = frame_times(result, fps, speed, max_frames)
    if ks.size == 0:
        raise ValueError("cannot animate an empty run (no samples)")
    out = Path(path)
    renderer = FrameRenderer(setup, result, P, dpi, speed)
    gif = out.with_suffix(".gif")
    if out.suffix.lower() != ".gif":
        try:
            frames = (renderer.render(int(k)) for k in ks)
            with atomic.replacing(out) as tmp:
                _write_mp4(frames, (renderer.width, renderer.height), fps, tmp)
            return out
        except EncoderUnavailable as err:
            warnings.warn(f"{err}; writing a GIF instead: {gif}", RuntimeWarning, stacklevel=2)
    with atomic.replacing(gif) as tmp:
        _write_gif(renderer, ks, fps, tmp)
    return gif
