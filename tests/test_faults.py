"""Faults survived: dying sweep workers, unwritable or full outputs, every CLI error path."""

import errno
import gc
import io
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import typer
from rich.console import Console
from typer.testing import CliRunner

import dualarm
import dualarm._io as dio
from dualarm._io import atomic_write_bytes, output_dir, staged_dir
from dualarm.cli import app
from dualarm.cli._output import GuardedGroup
from dualarm.cli.sweep import sweep_main
from dualarm.control import CONTROLLERS
from dualarm.errors import ConfigError, DualArmError, OutputError, WorkerLost
from dualarm.sim.bag import BagHook
from dualarm.trials.engine import (
    WORKER_LOST,
    Backend,
    TrialOptions,
    describe_exit,
    load_plugins,
    open_store,
    run_trials,
)
from dualarm.trials.store import TrialRecord, TrialStore
from dualarm.trials.sweep import run_sweep
from dualarm.trials.sweep_spec import Sweep
from short_trial import SHORT

runner = CliRunner()

PLUGIN = "fault_plugin"  # tests/fault_plugin.py
SHORT_SET = [arg for key, value in SHORT.items() for arg in ("--set", f"{key}={json.dumps(value)}")]
# paths that cannot be output folders, even for root: under /proc, below a regular file
UNDER_PROC = "/proc/no/such/dir"


@pytest.fixture
def plugin_registry():
    """Let a test import the fault plugin; afterwards the registry is as it was before."""
    before = dict(CONTROLLERS)
    sys.modules.pop(PLUGIN, None)
    yield
    CONTROLLERS.clear()
    CONTROLLERS.update(before)
    sys.modules.pop(PLUGIN, None)


def sweep_file(path, controllers, base=None, plugins=(PLUGIN,)):
    """A sweep file of SHORT trials with the fault plugin."""
    lines = [
        f'name = "{path.stem}"',
        'scenario = "paper-vibration"',
        f"controllers = {json.dumps(controllers)}",
        "seeds = 1",
        f"plugins = {json.dumps(list(plugins))}",
    ]
    lines.append("[base]")
    lines += [f"{json.dumps(k)} = {json.dumps(v)}" for k, v in {**SHORT, **(base or {})}.items()]
    path.write_text("\n".join(lines) + "\n")
    return path


def by_controller(summary):
    store = TrialStore(summary.out_dir)
    return {rec.controller: rec for rec in store.records()}


def leftovers(out):
    """Hidden temp folders and files anywhere below ``out`` (partial writes)."""
    return sorted(str(p.relative_to(out)) for p in Path(out).rglob(".*") if p.name != ".lock")


# ------------------------------------------------------------------ dying workers


def test_describe_exit_names_the_code_or_the_signal():
    assert describe_exit(1) == "exit code 1"
    assert describe_exit(-11) == "killed by signal SIGSEGV"
    assert describe_exit(-9).startswith("killed by signal SIGKILL (the out-of-memory killer")
    assert describe_exit(0) == "exit code 0 without reporting a result"


@pytest.mark.slow
def test_a_dying_worker_fails_only_its_own_trial(tmp_path, plugin_registry):
    """os._exit(1) in one trial and a segfault in another: both recorded, the rest finish.

    Two workers: "crash_exit" and "pid" start together, so "pid" is in flight when the first
    worker dies (it must not be blamed); "crash_segv" then runs on the replacement worker.
    """
    path = sweep_file(tmp_path / "faults.toml", ["crash_exit", "pid", "crash_segv"])
    sweep = Sweep.from_toml(path)
    out = tmp_path / "out"
    calls = []
    summary = run_sweep(sweep, out, workers=2, progress=lambda d, n: calls.append((d, n)))
    assert calls[-1] == (3, 3)
    assert (summary.n_run, summary.n_ok, summary.n_error, summary.n_lost) == (3, 1, 2, 2)
    assert summary.n_retried == 0
    recs = by_controller(summary)
    exit_rec, segv_rec, ok_rec = recs["crash_exit"], recs["crash_segv"], recs["pid"]
    assert exit_rec.status == segv_rec.status == "error"
    assert exit_rec.error_type == segv_rec.error_type == WORKER_LOST
    assert exit_rec.error == "worker died: exit code 1, while running this trial"
    assert segv_rec.error == "worker died: killed by signal SIGSEGV, while running this trial"
    assert exit_rec.pid != segv_rec.pid and os.getpid() not in (exit_rec.pid, segv_rec.pid)
    # the innocent trial in flight finished normally, with its result files
    assert ok_rec.status == "ok" and ok_rec.completed
    store = TrialStore(out)
    assert store.metrics(ok_rec.trial_id)["tracking_error_max_rad"] > 0
    assert sorted(p.name for p in store.path(exit_rec.trial_id).iterdir()) == ["trial.json"]
    assert leftovers(out) == []
    table = summary.table
    assert dict(zip(table["controller"], table["n_error"])) == {
        "crash_exit": 1,
        "pid": 0,
        "crash_segv": 1,
    }
    assert set(summary.failed) == {exit_rec.trial_id, segv_rec.trial_id}
    # a rerun finds all three finished; the CLI prints the failures with their causes
    buffer = io.StringIO()
    again = sweep_main(path, out, terminal=Console(file=buffer, width=200))
    assert (again.n_run, again.n_skipped) == (0, 3)
    text = buffer.getvalue()
    assert "2 trial(s) failed" in text
    assert "WorkerLost: worker died: killed by signal SIGSEGV" in text
    assert "0 run, 3 already finished, 1 ok, 2 failed, 0 retried" in text


@pytest.mark.slow
def test_dask_retries_a_lost_worker_trial_once(tmp_path, plugin_registry):
    """Dask: a trial whose worker dies once succeeds on its retry; one that always kills its
    worker is retried once, then recorded as failed."""
    marker = tmp_path / "crashed-once"
    path = sweep_file(
        tmp_path / "dask.toml",
        ["crash_once", "crash_exit"],
        base={"controllers.crash_once.marker": str(marker)},
    )
    summary = run_sweep(Sweep.from_toml(path), tmp_path / "out", backend="dask", workers=2)
    assert marker.is_file()  # the first attempt died
    assert (summary.n_run, summary.n_ok, summary.n_error) == (2, 1, 1)
    assert (summary.n_retried, summary.n_lost) == (2, 1)
    recs = by_controller(summary)
    assert recs["crash_once"].status == "ok" and recs["crash_once"].completed
    lost = recs["crash_exit"]
    assert lost.status == "error" and lost.error_type == WORKER_LOST
    assert lost.error.startswith("worker died: Dask worker lost twice (the trial was retried")
    assert lost.pid is None
    assert leftovers(summary.out_dir) == []


def test_a_death_ends_a_run_where_no_failure_is_an_outcome(tmp_path, plugin_registry):
    """TrialOptions(errors=()) (reproduce's E1-E3): a worker's death ends the run as
    WorkerLost and leaves the trial unfinished, so a rerun runs it again."""
    sweep = Sweep.from_toml(sweep_file(tmp_path / "e.toml", ["crash_exit"]))
    with open_store(tmp_path / "out") as (store, _):
        with pytest.raises(WorkerLost, match=r"trial crash_exit-s0-\w+: worker died: exit code 1"):
            run_trials(
                store,
                sweep.trials(),
                {sweep.scenario: sweep.base_scenario},
                Backend("local", workers=1),
                TrialOptions(errors=()),
            )
        assert store.finished_ids() == [] and leftovers(tmp_path / "out") == []


@pytest.mark.slow
def test_workers_that_die_while_starting_end_the_run_blaming_no_trial(tmp_path):
    """A script without the ``__main__`` guard: every spawned worker dies importing it."""
    sweep = sweep_file(tmp_path / "s.toml", ["pid"], plugins=())
    script = tmp_path / "unguarded.py"
    script.write_text(
        "from dualarm.trials import Sweep, run_sweep\n"
        f"run_sweep(Sweep.from_toml({str(sweep)!r}), {str(tmp_path / 'out')!r}, "
        "workers=1)\n"
    )
    src = Path(dualarm.__file__).resolve().parents[1]
    proc = subprocess.run(
        [sys.executable, str(script)],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(src)},
        timeout=300,
        check=False,
    )
    assert proc.returncode == 1
    assert proc.stderr.rstrip().endswith(
        "dualarm.errors.WorkerLost: a worker process died while starting (exit code 1), before "
        "it ran a trial; workers are spawned and import the main module, so a script must "
        "start the run under `if __name__ == '__main__':`"
    )
    assert TrialStore(tmp_path / "out").finished_ids() == []


def test_plugins_are_checked_and_named(tmp_path, plugin_registry):
    with pytest.raises(ConfigError, match=r"p\.toml: plugins: 'no such' is not a module name"):
        Sweep.from_toml(sweep_file(tmp_path / "p.toml", ["pid"], plugins=["no such"]))
    with pytest.raises(
        ConfigError,
        match=r"plugins: cannot import 'dualarm_no_such_plugin': ModuleNotFoundError",
    ):
        load_plugins(["dualarm_no_such_plugin"])
    with pytest.raises(ConfigError, match=r"plugins must be a list of module names"):
        load_plugins("fault_plugin")
    # without the plugin, its controllers are unknown
    with pytest.raises(ConfigError, match=r"unknown controller 'crash_exit'; valid: pid"):
        Sweep.from_toml(sweep_file(tmp_path / "q.toml", ["crash_exit"], plugins=()))
    # with it, they are; the plugin is part of the trial (and of its id)
    sweep = Sweep.from_toml(sweep_file(tmp_path / "r.toml", ["crash_exit"]))
    (trial,) = sweep.trials()
    assert trial.plugins == (PLUGIN,) and "crash_exit" in CONTROLLERS
    assert sweep.to_dict()["plugins"] == [PLUGIN]


# ------------------------------------------------------------------ outputs


def test_output_dir_under_proc_is_an_output_error():
    with pytest.raises(OutputError, match=r"cannot write the output folder '/proc/no/such/dir'"):
        output_dir(UNDER_PROC)
    assert not Path("/proc/no").exists()
    # an existing folder no one may write into, root included
    with pytest.raises(OutputError, match=r"'/proc'"):
        output_dir("/proc")
    assert issubclass(OutputError, DualArmError) and issubclass(OutputError, OSError)


def test_output_dir_below_a_file_leaves_nothing(tmp_path):
    blocker = tmp_path / "results.txt"
    blocker.write_text("keep me")
    with pytest.raises(OutputError, match=r"results\.txt/run'.*a part of the path is a file"):
        output_dir(blocker / "run")
    with pytest.raises(OutputError, match=r"a file of that name exists where a folder"):
        output_dir(blocker)
    assert blocker.read_text() == "keep me" and sorted(tmp_path.iterdir()) == [blocker]


def test_output_dir_removes_the_folders_it_made_when_the_probe_fails(tmp_path, monkeypatch):
    def no_space(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(dio.tempfile, "mkstemp", no_space)
    with pytest.raises(OutputError, match=r"new/deeper'.*no space left on the device"):
        output_dir(tmp_path / "new" / "deeper")
    assert list(tmp_path.iterdir()) == []


class FullDisk:
    """A file object that takes ``room`` bytes, then fails as a full disk does (ENOSPC)."""

    def __init__(self, fh, room):
        self.fh, self.room = fh, room

    def write(self, data):
        data = bytes(data)
        if len(data) > self.room:
            self.fh.write(data[: self.room])
            self.room = 0
            raise OSError(errno.ENOSPC, "No space left on device")
        self.room -= len(data)
        return self.fh.write(data)

    def __getattr__(self, name):
        return getattr(self.fh, name)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.fh.close()


@pytest.fixture
def full_disk(monkeypatch):
    """Every atomic write gets 100 bytes of room; then the disk is full."""
    real = os.fdopen

    def fdopen(fd, *args, **kwargs):
        return FullDisk(real(fd, *args, **kwargs), room=100)

    monkeypatch.setattr(dio.os, "fdopen", fdopen)


def test_full_disk_leaves_the_old_file_and_no_partial(tmp_path, full_disk):
    target = tmp_path / "metrics.json"
    target.write_bytes(b"old")
    with pytest.raises(OutputError, match=r"metrics\.json': no space left on the device"):
        atomic_write_bytes(target, b"x" * 1000)
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["metrics.json"]
    atomic_write_bytes(tmp_path / "small.txt", b"fits")  # 4 bytes fit
    assert (tmp_path / "small.txt").read_bytes() == b"fits"


def test_staged_dir_is_all_or_nothing(tmp_path, full_disk):
    out = tmp_path / "run"
    with pytest.raises(OutputError, match=r"run/b\.bin': no space left"):
        with staged_dir(out) as stage:
            atomic_write_bytes(stage / "a.txt", b"small")
            atomic_write_bytes(stage / "b.bin", b"y" * 1000)
    assert list(out.iterdir()) == []
    with staged_dir(out) as stage:
        atomic_write_bytes(stage / "a.txt", b"small")
    assert sorted(p.name for p in out.iterdir()) == ["a.txt"]


@pytest.fixture
def full_disk_mcap(monkeypatch):
    """``room(n)``: every MCAP file rosbags writes gets n bytes, then the disk is full.

    Returns the list of the fake disks made (one per bag), to see how much was written.
    """
    from rosbags.rosbag2 import storage_mcap

    real = storage_mcap.McapWriter.__init__
    disks = []

    def room(n):
        def init(self, path, compression):
            real(self, path, compression)  # writes the 8-byte magic and the header record
            self.bio = FullDisk(self.bio, room=n)
            disks.append(self.bio)

        monkeypatch.setattr(storage_mcap.McapWriter, "__init__", init)
        return disks

    return room


def home_to_ready():
    robot = dualarm.load_robot("sda10")
    return dualarm.plan_synchronized(robot.pose("home"), robot.pose("ready"), robot.limits)


@pytest.mark.parametrize("suffix", ["yaml", "csv", "mcap"])
def test_an_export_on_a_full_disk_leaves_the_old_file_and_no_partial(
    tmp_path, monkeypatch, full_disk_mcap, suffix
):
    traj = home_to_ready()
    target = tmp_path / f"plan.{suffix}"
    target.write_bytes(b"old")
    if suffix == "mcap":
        full_disk_mcap(100)
    else:
        real = os.fdopen
        monkeypatch.setattr(dio.os, "fdopen", lambda fd, *a, **k: FullDisk(real(fd, *a, **k), 100))
    with pytest.raises(
        OutputError,
        match=rf"cannot write the output file '{target}': no space "
        r"left on the device$",
    ):
        dualarm.export_trajectory(traj, target)
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == [target.name]  # no temp file or folder


def test_plan_export_on_a_full_disk_exits_2_naming_the_file(tmp_path, full_disk_mcap):
    full_disk_mcap(100)
    out = tmp_path / "plan.mcap"
    result = runner.invoke(
        app, ["plan", "--to", "ready", "--export", str(out)], env={"COLUMNS": "300"}
    )
    assert result.exit_code == 2, result.output
    assert f"error: cannot write the output file '{out}': no space left on the device" in (
        result.output.replace("\n", "")
    )
    assert "Traceback" not in result.output and list(tmp_path.iterdir()) == []


def test_a_run_bag_on_a_disk_that_fills_mid_run_is_an_output_error(tmp_path, full_disk_mcap):
    """1.5 MB of room: the first 1 MiB chunk is written during the run, the next one fails.

    The error is the OutputError itself (the loop passes it on, not as a HookError), and the
    partial bag (its temp folder) is gone.
    """
    disks = full_disk_mcap(1_500_000)
    bag = tmp_path / "run.mcap"
    scn = dualarm.load_scenario("paper-vibration", overrides=SHORT)
    with pytest.raises(OutputError) as caught:
        dualarm.simulate(scn, "pid", hooks=[BagHook(bag)])
    assert str(caught.value) == f"cannot write the output file '{bag}': no space left on the device"
    (disk,) = disks
    assert disk.room < 1_500_000 - 2**20  # more than one chunk had reached the disk
    gc.collect()
    assert list(tmp_path.iterdir()) == []


def test_cli_simulate_bag_on_a_full_disk_exits_2_naming_the_bag(tmp_path, full_disk_mcap):
    full_disk_mcap(100)
    bag = tmp_path / "run.mcap"
    result = runner.invoke(
        app,
        ["simulate", "paper-vibration", "--controller", "pid", *SHORT_SET, "--bag", str(bag)],
        env={"COLUMNS": "300"},
    )
    assert result.exit_code == 2, result.output
    assert f"error: cannot write the output file '{bag}': no space left on the device" in (
        result.output.replace("\n", "")
    )
    assert "Traceback" not in result.output
    gc.collect()
    assert list(tmp_path.iterdir()) == []


def test_store_commit_on_a_full_disk_leaves_the_trial_unfinished(tmp_path, monkeypatch):
    store = TrialStore(tmp_path)
    real_open = open

    def full_open(path, mode="r", *args, **kwargs):
        fh = real_open(path, mode, *args, **kwargs)
        return FullDisk(fh, room=10) if "w" in mode else fh

    monkeypatch.setattr("builtins.open", full_open)
    rec = TrialRecord(
        trial_id="pid-s0-x",
        controller="pid",
        seed=0,
        overrides={},
        status="error",
        wall_time_s=0.1,
        error="e",
    )
    with pytest.raises(OutputError, match=r"trial folder .*pid-s0-x'.*no space left"):
        store.commit(rec)
    monkeypatch.undo()
    assert store.record("pid-s0-x") is None and list(store.trials_dir.iterdir()) == []


def test_sweep_into_an_unwritable_folder_fails_before_any_trial(tmp_path, plugin_registry):
    sweep = Sweep.from_toml(sweep_file(tmp_path / "s.toml", ["crash_exit"]))
    with pytest.raises(OutputError, match=r"'/proc/no/such/dir'"):
        run_sweep(sweep, UNDER_PROC, workers=1)
    result = runner.invoke(app, ["sweep", str(tmp_path / "s.toml"), "--out", UNDER_PROC])
    assert result.exit_code == 2, result.output
    assert "/proc/no/such/dir" in result.output and "Traceback" not in result.output


@pytest.mark.parametrize(
    ("where", "option"), [("proc", "--out"), ("below_file", "--out"), ("proc", "--bag")]
)
def test_cli_simulate_unwritable_out_exits_2_before_running(tmp_path, monkeypatch, where, option):
    def must_not_run(*args, **kwargs):
        raise AssertionError(f"the simulation ran although {option} is unwritable")

    monkeypatch.setattr("dualarm.cli.simulate.run_simulation", must_not_run)
    (tmp_path / "file").write_text("")
    out = UNDER_PROC if where == "proc" else str(tmp_path / "file" / "run")
    arg = out if option == "--out" else out + "/run.mcap"
    result = runner.invoke(app, ["simulate", "paper-nominal", option, arg], env={"COLUMNS": "300"})
    assert result.exit_code == 2, result.output
    assert f"error: cannot write the output folder of {option} '{out}'" in result.output
    assert "Traceback" not in result.output and not isinstance(result.exception, Exception)


def test_cli_simulate_on_a_full_disk_writes_no_file(tmp_path, full_disk):
    out = tmp_path / "run"
    result = runner.invoke(
        app,
        ["simulate", "paper-vibration", "--controller", "pid", *SHORT_SET, "--out", str(out)],
        env={"COLUMNS": "300"},
    )
    assert result.exit_code == 2, result.output
    assert "no space left on the device" in result.output and "Traceback" not in result.output
    assert f"'{out / 'timeseries.parquet'}'" in result.output.replace("\n", "")
    assert list(out.iterdir()) == []  # no timeseries, no metrics, no staging folder


@pytest.mark.parametrize(
    ("argv", "heavy"),
    [
        (["reproduce", "--quick", "--out", UNDER_PROC], "run_paper_experiments"),
        (["render", "paper-nominal", "--out", UNDER_PROC + "/run.mp4"], "render_video"),
        (["bench", "--quick", "--json", UNDER_PROC + "/bench.json"], "run_benchmarks"),
    ],
)
def test_cli_unwritable_outputs_exit_2_before_any_work(monkeypatch, argv, heavy):
    def must_not_run(*args, **kwargs):
        raise AssertionError(f"{heavy} ran although the output is unwritable")

    module = {
        "run_paper_experiments": "dualarm.cli.reproduce",
        "render_video": "dualarm.cli.render",
        "run_benchmarks": "dualarm.bench.suite",
    }[heavy]
    monkeypatch.setattr(f"{module}.{heavy}", must_not_run)
    result = runner.invoke(app, argv, env={"COLUMNS": "300"})
    assert result.exit_code == 2, result.output
    assert "cannot write the output folder" in result.output and "/proc/no" in result.output


def test_the_reported_case_end_to_end_no_traceback():
    """``dualarm simulate paper-nominal --out /proc/no/such/dir`` as a user runs it."""
    src = Path(dualarm.__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": str(src), "COLUMNS": "300"}
    proc = subprocess.run(
        [sys.executable, "-m", "dualarm", "simulate", "paper-nominal", "--out", UNDER_PROC],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert proc.stdout == (
        "error: cannot write the output folder of --out '/proc/no/such/dir': No such file or "
        "directory (at '/proc/no')\n"
    )
    assert proc.stderr == ""


# ------------------------------------------------------------------ CLI errors


def test_every_command_runs_inside_the_guarded_group():
    group = typer.main.get_command(app)
    assert isinstance(group, GuardedGroup)
    assert {"simulate", "plan", "sweep", "reproduce", "render", "bench", "models"} <= set(
        group.commands
    )


def test_a_command_added_later_gets_the_handling():
    extra = typer.Typer(cls=GuardedGroup)

    @extra.callback()
    def root(debug: bool = typer.Option(False, "--debug")) -> None:
        """Root."""

    @extra.command()
    def tune() -> None:
        """A new command that hits a library error."""
        raise ConfigError("tune: budget must be >= 1, got 0")

    result = runner.invoke(extra, ["tune"])
    assert result.exit_code == 2
    assert result.output == "error: tune: budget must be >= 1, got 0\n"


def test_library_error_is_one_paragraph_and_exit_2():
    result = runner.invoke(
        app,
        ["simulate", "paper-nominal", "--set", "task.box_mass_kg=-1", "--set", "task.dwell_s=-2"],
        env={"COLUMNS": "300"},
    )
    assert result.exit_code == 2
    lines = result.output.rstrip("\n").split("\n")
    assert lines[0].startswith("error: invalid scenario paper-nominal.toml (2 errors):")
    assert all(line.strip() for line in lines)  # one paragraph: no blank line
    assert "Traceback" not in result.output


def test_unexpected_exception_is_short_with_the_debug_hint(monkeypatch):
    def boom(*args, **kwargs):
        raise RuntimeError("boom\nsecond line")

    monkeypatch.setattr("dualarm.cli.plan.plan_synchronized", boom)
    result = runner.invoke(app, ["plan", "--to", "ready"], env={"COLUMNS": "300"})
    assert result.exit_code == 1
    assert result.output == (
        "unexpected error: RuntimeError: boom\n"
        "run again as `dualarm --debug ...` to see the traceback\n"
    )
    debug = runner.invoke(app, ["--debug", "plan", "--to", "ready"])
    assert isinstance(debug.exception, RuntimeError) and str(debug.exception).startswith("boom")
    assert debug.exit_code == 1


def test_os_error_naming_a_file_is_exit_2(monkeypatch):
    def unreadable(*args, **kwargs):
        raise PermissionError(errno.EACCES, "Permission denied", "/data/robot.urdf")

    monkeypatch.setattr("dualarm.cli.models.load_robot", unreadable)
    result = runner.invoke(app, ["models", "sda10"])
    assert result.exit_code == 2
    assert result.output == "error: Permission denied: /data/robot.urdf\n"


def test_ctrl_c_exits_130(monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("dualarm.cli.models.load_robot", interrupted)
    result = runner.invoke(app, ["models", "sda10"])
    assert result.exit_code == 130 and result.output == "interrupted\n"


@pytest.mark.parametrize("mask", [0o022, 0o077, 0o002])
def test_an_atomic_write_gets_the_mode_a_plain_open_gives(tmp_path, mask):
    # mkstemp's private 0600 must not outlive the rename: a result file is as readable as
    # any file the user's umask lets open() make
    old = os.umask(mask)
    try:
        atomic_write_bytes(tmp_path / "atomic.json", b"{}")
        (tmp_path / "plain.json").write_bytes(b"{}")
    finally:
        os.umask(old)
    mode = (tmp_path / "atomic.json").stat().st_mode & 0o777
    assert mode == (tmp_path / "plain.json").stat().st_mode & 0o777 == 0o666 & ~mask
