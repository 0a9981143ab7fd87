import re
import sys
from pathlib import Path

import imageio.v2 as imageio
import imageio_ffmpeg  # noqa: F401 - the video extra's encoder: a missing one fails here
import numpy as np
import pytest

import dualarm as da
from dualarm.errors import OutputError
from dualarm.report.video import (
    FrameHook,
    VideoInfo,
    render_frame,
    render_video,
    task_camera,
)
from dualarm.run import build_plant, prepare_run
from dualarm.sim import Episode, run
from dualarm.tasks import build_task

WIDTH, HEIGHT, FPS, DURATION_S = 160, 128, 10, 1.0


@pytest.fixture(scope="module")
def short_scenario():
    return da.load_scenario("paper-nominal", overrides={"timing.settle_s": 0.2})


@pytest.fixture(scope="module")
def clip(short_scenario, tmp_path_factory):
    out = tmp_path_factory.mktemp("video") / "clip.mp4"
    steps = []
    info = render_video(
        short_scenario,
        "pid",
        out,
        fps=FPS,
        width=WIDTH,
        height=HEIGHT,
        duration_s=DURATION_S,
        progress=lambda k, n: steps.append((k, n)),
    )
    return info, steps


def _decode(path):
    """(frame count, (width, height), first frame).

    Only the first frame is read: imageio-ffmpeg leaves its pipes open (a ResourceWarning, an
    error here) when a reader is iterated to the end of the file.
    """
    with imageio.get_reader(str(path)) as reader:
        return reader.count_frames(), reader.get_meta_data()["size"], np.asarray(reader.get_data(0))


def test_clip_has_the_requested_frames_and_size(clip):
    info, _ = clip
    assert isinstance(info, VideoInfo)
    assert info.path.exists() and info.path.stat().st_size > 0
    assert (info.n_frames, info.width, info.height, info.fps) == (10, WIDTH, HEIGHT, 10.0)
    n_frames, size, first = _decode(info.path)
    assert n_frames == info.n_frames
    assert tuple(size) == (WIDTH, HEIGHT)
    assert first.shape == (HEIGHT, WIDTH, 3)


def test_first_frame_is_a_picture(clip):
    first = _decode(clip[0].path)[2].astype(float)
    assert first.std() > 10.0
    colours = np.unique(first.reshape(-1, 3).round(-1), axis=0)
    assert len(colours) > 20


def test_progress_reaches_the_end(clip):
    _, steps = clip
    assert steps and steps[-1][0] == steps[-1][1]


def test_frames_are_due_at_k_over_fps_of_run_time(short_scenario):
    """Frame k is taken at the first control step whose time reaches k / fps after settling."""
    setup = prepare_run(short_scenario, "pid")
    taken = []
    hook = FrameHook(25.0, 12, lambda k, t: taken.append((k, t, setup.plant.data.time)))
    episode = setup.episode
    # the same parts, filmed for 0.5 s only
    short = Episode(
        episode.plant,
        episode.controller,
        setup.task,
        episode.sensor,
        episode.timing,
        episode.safety,
        duration_s=0.5,
    )
    run(short, [hook])
    assert [k for k, _, _ in taken] == list(range(12))
    for k, t_run, sim_time in taken:
        assert t_run == pytest.approx(k / 25.0)
        # the plant's time (the record time) is the frame's time (to half a physics step),
        # except the last frame, taken at the end of the 0.5 s record when 11 / 25 s < 0.5 s
        # is already reached
        assert sim_time == pytest.approx(t_run, abs=2.6e-4)


def test_free_tracking_is_filmed_too(tmp_path):
    scn = da.load_scenario("sda10-free-tracking", overrides={"timing.settle_s": 0.0})
    info = render_video(
        scn,
        "pid",
        tmp_path / "free.mp4",
        fps=FPS,
        width=WIDTH,
        height=HEIGHT,
        duration_s=DURATION_S,
    )
    n_frames, size, first = _decode(info.path)
    assert n_frames == 10 and tuple(size) == (WIDTH, HEIGHT)
    assert first.std() > 5.0


def test_render_frame_of_a_plant(short_scenario):
    task = build_task(short_scenario)
    plant = build_plant(short_scenario, task)
    plant.reset(task.q0)
    task.initialize(plant, np.random.default_rng(0))
    image = render_frame(plant, task_camera(task), 96, 64)
    assert image.shape == (64, 96, 3) and image.dtype == np.uint8
    assert image.std() > 10.0


@pytest.mark.parametrize("name", ["run.avi", "run", "run.mp4.gif"])
def test_bad_suffix_is_a_config_error(tmp_path, name):
    with pytest.raises(da.ConfigError, match=r"\.mp4"):
        render_video("paper-nominal", "pid", tmp_path / name)
    assert not (tmp_path / name).exists()


@pytest.mark.parametrize(("width", "height"), [(161, 128), (160, 8), (160.0, 128)])
def test_bad_size_is_a_config_error(tmp_path, width, height):
    with pytest.raises(da.ConfigError, match="width|height"):
        render_video("paper-nominal", "pid", tmp_path / "a.mp4", width=width, height=height)


@pytest.mark.parametrize("kwargs", [{"fps": 0}, {"fps": 5000}, {"duration_s": -1.0}])
def test_bad_fps_or_duration_is_a_config_error(tmp_path, kwargs):
    with pytest.raises(da.ConfigError, match="fps|duration_s"):
        render_video("paper-nominal", "pid", tmp_path / "a.mp4", **kwargs)


def test_missing_ffmpeg_says_how_to_install(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)
    with pytest.raises(da.ConfigError, match=r'pip install "dualarm\[video\]"'):
        render_video("paper-nominal", "pid", tmp_path / "a.mp4")


class _StoppingEncoder:
    """A frame sink that takes ``good`` frames, then fails as imageio-ffmpeg's does when
    ffmpeg has stopped (a full disk): an OSError whose text starts with the pipe's error."""

    def __init__(self, path, good):
        self.path, self.good, self.sent = Path(path), good, 0

    def send(self, frame):
        if frame is None:  # the start
            return
        if self.sent == self.good:
            raise OSError(
                "[Errno 32] Broken pipe\n\nFFMPEG COMMAND:\nffmpeg -y ...\n\nFFMPEG "
                "STDERR OUTPUT:\n"
            )
        with self.path.open("ab") as fh:
            fh.write(b"part of a frame")
        self.sent += 1

    def close(self):
        pass


@pytest.fixture
def stopping_encoder(monkeypatch):
    """The video writer fails at frame 3; returns the encoders made."""
    made = []

    def writer(path, width, height, fps):
        made.append(_StoppingEncoder(path, good=3))
        return made[-1]

    monkeypatch.setattr("dualarm.report.video._video_writer", writer)
    return made


def test_an_encoder_failing_mid_way_is_an_output_error(short_scenario, tmp_path, stopping_encoder):
    out = tmp_path / "clip.mp4"
    out.write_bytes(b"old video")
    expected = (
        f"cannot write the output file '{out}': the encoder (ffmpeg) stopped taking "
        "frames at frame 3 of 5 ([Errno 32] Broken pipe)"
    )
    with pytest.raises(OutputError, match=re.escape(expected)):
        render_video(short_scenario, "pid", out, fps=10, width=32, height=32, duration_s=0.5)
    (encoder,) = stopping_encoder
    assert encoder.sent == 3 and encoder.path.parent == tmp_path and encoder.path != out
    assert not encoder.path.exists()  # the partial video is removed
    assert out.read_bytes() == b"old video" and sorted(tmp_path.iterdir()) == [out]


def test_cli_render_failing_mid_way_exits_2_and_leaves_nothing(tmp_path, stopping_encoder):
    from typer.testing import CliRunner

    from dualarm.cli import app

    out = tmp_path / "clip.mp4"
    render = ["render", "paper-nominal", "--controller", "pid", "--out", str(out)]
    options = ["--duration", "0.5", "--fps", "10", "--width", "32", "--height", "32"]
    result = CliRunner().invoke(app, [*render, *options], env={"COLUMNS": "400"})
    assert result.exit_code == 2, result.output
    text = result.output.lstrip("\n")  # after the (transient) progress bar
    assert text.startswith(
        f"error: cannot write the output file '{out}': the encoder (ffmpeg) "
        "stopped taking frames at frame 3 of 5"
    )
    assert "Traceback" not in result.output and list(tmp_path.iterdir()) == []


class _TruncatingEncoder:
    """The real encoder, whose file loses its second half when it closes (after all frames)."""

    def __init__(self, writer, path):
        self.writer, self.path = writer, path

    def send(self, frame):
        return self.writer.send(frame)

    def close(self):
        self.writer.close()
        if self.path.exists() and self.path.stat().st_size > 0:
            data = self.path.read_bytes()
            self.path.write_bytes(data[: len(data) // 2])


def test_an_encoder_failing_after_the_last_frame_is_an_output_error(
    short_scenario, tmp_path, monkeypatch
):
    from dualarm.report import video

    real = video._video_writer
    made = []

    def writer(path, width, height, fps):
        made.append(_TruncatingEncoder(real(path, width, height, fps), path))
        return made[-1]

    monkeypatch.setattr("dualarm.report.video._video_writer", writer)
    out = tmp_path / "clip.mp4"
    out.write_bytes(b"old video")
    with pytest.raises(
        OutputError,
        match=re.escape(
            f"cannot write the output file '{out}': the encoder (ffmpeg) took all 5 frames but"
        ),
    ):
        render_video(short_scenario, "pid", out, fps=10, width=32, height=32, duration_s=0.5)
    assert out.read_bytes() == b"old video" and sorted(tmp_path.iterdir()) == [out]
    assert not made[0].path.exists()  # the broken file is removed
