"""What the reader must compare in Fig. 4-6 and in ``dualarm plan --plot``, checked on the artists.

Fig. 4 and 6: the judged run on top of the others, every sample over a_max marked (the densest
excursions zoomed), the counts in the legend. Fig. 5: desired on top of the actual curves and
an error panel |q - q_ref| on a log scale per joint. The plan: one column per joint group,
v and a over their limits, the legends outside every axes.
"""

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.transforms import Bbox

from dualarm.experiments.paper import OURS, VIBRATION
from dualarm.experiments.tracking import _accel_figure, _trajectory_figure, over_a_max
from dualarm.planning import plan_synchronized
from dualarm.report.figures import plot_trajectory
from dualarm.robot import load_robot
from synthetic_run import A_MAX, DT_S, four_joint_result

STEPS = 970
LOWER = (1, 3)  # the lower joints Fig. 4 and 6 show, left and right
JUDGED = f"after: {OURS}"


def run(scale, spikes=(), seed=0):
    """A 9.7 s run whose accelerations are ``scale`` times a sine below a_max, but ``spikes``.

    ``spikes``: (joint index, sample index, acceleration [rad/s^2]). ``scale`` tells the runs'
    traces apart; ``seed`` their tracking errors.
    """
    rng = np.random.default_rng(seed)
    t = (np.arange(STEPS) + 1) * DT_S
    q_ref = np.outer(np.sin(t), [0.1, 0.2, -0.1, -0.2])
    q = q_ref + 1e-3 * (1 + seed) * rng.standard_normal(q_ref.shape)
    a = scale * np.outer(np.cos(3 * t), A_MAX)
    for joint, k, value in spikes:
        a[k, joint] = value
    return four_joint_result(
        q, q_ref, a, controller="composite", seed=seed, scenario={"name": VIBRATION}
    )


# a cluster of excursions at samples 300-305 (one of them exactly at a_max: not over it), and
# a lone one at sample 800, outside the zoom
CLUSTER = ((1, 300, -4.3), (1, 301, -4.6), (1, 302, -4.0), (1, 305, -4.2), (1, 800, 4.4))


@pytest.fixture
def fig6_runs():
    """PID first and the judged run second, as Fig. 6 has them: drawing order is not input order."""
    return {
        "before: PID": run(0.6, CLUSTER + ((3, 310, 5.0),)),
        JUDGED: run(0.5, ((1, 301, -4.1), (3, 311, -4.2))),
        "after: composite, fuzzy model (paper)": run(0.55, ((1, 303, -4.8),)),
        "after: composite, fuzzy model fixed": run(0.5001, ((1, 301, -4.1),)),
    }


def _traces(ax, runs, joint):
    """Run label -> the line drawing its acceleration of ``joint`` in ``ax``."""
    out = {}
    for line in ax.get_lines():
        for label, res in runs.items():
            if line.get_linestyle() == "-" and np.array_equal(line.get_ydata(), res.a[:, joint]):
                out[label] = line
    assert len(out) == len(runs)
    return out


def _markers(ax):
    return [line for line in ax.get_lines() if line.get_linestyle() == "None"]


def _overlap_px(a: Bbox, b: Bbox) -> float:
    """The area the two boxes share [px^2], 0 when they are apart."""
    both = Bbox.intersection(a, b)
    return 0.0 if both is None else max(both.width, 0.0) * max(both.height, 0.0)


def _legends_clear_of_axes(fig):
    FigureCanvasAgg(fig).draw()
    renderer = fig.canvas.get_renderer()
    legends = [*fig.legends, *(ax.get_legend() for ax in fig.axes if ax.get_legend())]
    assert legends
    for legend in legends:
        box = legend.get_window_extent(renderer)
        for ax in fig.axes:
            assert _overlap_px(box, ax.get_window_extent(renderer)) < 1.0, (legend, ax)


def test_fig6_draws_the_judged_run_last_on_top_of_the_others(fig6_runs):
    fig = _accel_figure(fig6_runs, "Fig. 6", judged=JUDGED)
    assert len(fig.axes) == 4  # per arm: the whole run and the zoom
    for ax, joint in zip(fig.axes, (1, 1, 3, 3)):
        traces = _traces(ax, fig6_runs, joint)
        judged = traces.pop(JUDGED)
        assert all(judged.get_zorder() > other.get_zorder() for other in traces.values())
        order = [line for line in ax.get_lines() if line in (judged, *traces.values())]
        assert order[-1] is judged  # drawn last as well
        assert judged.get_alpha() in (None, 1.0)
        assert all(other.get_alpha() < 1.0 for other in traces.values())
        assert judged.get_linewidth() > max(o.get_linewidth() for o in traces.values())
        # every marker above every trace, the judged run's above the others'
        zorders = sorted(m.get_zorder() for m in _markers(ax))
        assert zorders[0] > judged.get_zorder()
        assert _markers(ax)[-1].get_zorder() == zorders[-1] > zorders[0]
    # the default: the first run is the judged one
    first = _accel_figure({JUDGED: fig6_runs[JUDGED], "PID": fig6_runs["before: PID"]}, "Fig. 4")
    traces = _traces(first.axes[0], {JUDGED: fig6_runs[JUDGED], "PID": fig6_runs["before: PID"]}, 1)
    assert traces[JUDGED].get_zorder() > traces["PID"].get_zorder()


def test_fig6_marks_every_sample_over_a_max_and_counts_it(fig6_runs):
    fig = _accel_figure(fig6_runs, "Fig. 6", judged=JUDGED)
    full_left, zoom_left, full_right, zoom_right = fig.axes
    for full, zoom, joint in ((full_left, zoom_left, 1), (full_right, zoom_right, 3)):
        legend = [t.get_text() for t in full.get_legend().get_texts()]
        assert legend[0].startswith(JUDGED)  # the judged run first
        assert any("a_{max}" in text for text in legend)
        for label, res in fig6_runs.items():
            over = np.abs(res.a[:, joint]) > A_MAX[joint]
            n = int(over.sum())
            assert f"{label}: {n} samples over a_max" in legend, legend
            mine = [
                m for m in _markers(full) if m.get_label() == f"{label}: {n} samples over a_max"
            ]
            assert len(mine) == 1 and len(mine[0].get_xdata()) == n
            np.testing.assert_array_equal(mine[0].get_xdata(), res.t[over])
            np.testing.assert_array_equal(mine[0].get_ydata(), res.a[over, joint])
            np.testing.assert_array_equal(over, over_a_max(res, joint))
        # the zoom marks the same samples (every run's), and +-a_max is drawn in both panels
        assert sum(len(m.get_xdata()) for m in _markers(zoom)) == sum(
            int(over_a_max(res, joint).sum()) for res in fig6_runs.values()
        )
        for ax in (full, zoom):
            levels = {
                float(line.get_ydata()[0]) for line in ax.get_lines() if len(line.get_ydata()) == 2
            }
            assert {A_MAX[joint], -A_MAX[joint]} <= levels
    # the left lower joint: the sample exactly at a_max is not over it; PID has 4, one lone
    assert "before: PID: 4 samples over a_max" in [
        t.get_text() for t in full_left.get_legend().get_texts()
    ]
    # the zoom holds the cluster (samples 300-305) and not the lone excursion at sample 800
    t = fig6_runs[JUDGED].t
    lo, hi = zoom_left.get_xlim()
    assert lo <= t[300] and t[305] <= hi and not lo <= t[800] <= hi
    assert hi - lo == pytest.approx(0.2)
    y_lo, y_hi = zoom_left.get_ylim()
    assert y_lo < -4.8 and y_hi > -4.0  # the deepest excursion and the -a_max line inside


def test_fig6_zooms_on_the_closest_approach_without_excursions():
    runs = {JUDGED: run(0.5), "PID": run(0.6, ((1, 600, 3.9),))}
    fig = _accel_figure(runs, "Fig. 4")
    lo, hi = fig.axes[1].get_xlim()
    assert lo <= runs["PID"].t[600] <= hi
    assert "PID: 0 samples over a_max" in [
        t.get_text() for t in fig.axes[0].get_legend().get_texts()
    ]


def test_fig6_legends_lie_outside_the_axes(fig6_runs):
    _legends_clear_of_axes(_accel_figure(fig6_runs, "Fig. 6", judged=JUDGED))


def test_fig6_rejects_an_unknown_judged_run(fig6_runs):
    with pytest.raises(Exception, match="judged run"):
        _accel_figure(fig6_runs, "Fig. 6", judged="nobody")


@pytest.fixture
def fig5_variants():
    return {
        OURS: run(0.5, seed=0),
        "composite, fuzzy model (paper)": run(0.5, seed=3),
        "composite, fuzzy model fixed": run(0.5, seed=1),
    }


def test_fig5_has_a_log_error_panel_of_abs_error_per_joint(fig5_variants):
    fig = _trajectory_figure(fig5_variants, "Fig. 5", paper_max_rad=0.08)
    axes = np.array(fig.axes).reshape(4, 2)  # angles and errors of the left, then right arm
    joints = {(0, 0): 0, (0, 1): 1, (1, 0): 2, (1, 1): 3}
    for (arm, col), joint in joints.items():
        angle_ax, error_ax = axes[2 * arm, col], axes[2 * arm + 1, col]
        assert error_ax.get_yscale() == "log" and angle_ax.get_yscale() == "linear"
        assert "|q - q_ref|" in error_ax.get_ylabel() and "[rad]" in error_ax.get_ylabel()
        lines = {}
        for line in error_ax.get_lines():
            for label, res in fig5_variants.items():
                error = np.abs(res.q[:, joint] - res.q_ref[:, joint])
                if len(line.get_ydata()) == STEPS and np.allclose(line.get_ydata(), error):
                    lines[label] = line
        assert set(lines) == set(fig5_variants)  # every variant's |q - q_ref|, exactly
        ours = lines.pop(OURS)
        assert all(ours.get_zorder() > other.get_zorder() for other in lines.values())
        paper = [line for line in error_ax.get_lines() if len(line.get_ydata()) == 2]
        assert [float(line.get_ydata()[0]) for line in paper] == [0.08]
        lo, hi = error_ax.get_ylim()
        assert lo > 0 and hi > 0.08
        # the desired angle on top of the actual ones, dashed and thinner
        desired = [line for line in angle_ax.get_lines() if line.get_linestyle() == "--"]
        assert len(desired) == 1
        np.testing.assert_array_equal(desired[0].get_ydata(), fig5_variants[OURS].q_ref[:, joint])
        actual = [line for line in angle_ax.get_lines() if line is not desired[0]]
        assert len(actual) == len(fig5_variants)
        assert all(desired[0].get_zorder() > line.get_zorder() for line in actual)
        assert all(desired[0].get_linewidth() < line.get_linewidth() for line in actual)
        assert actual[-1].get_label() == f"actual: {OURS}"  # the headline drawn last
    _legends_clear_of_axes(fig)


def test_fig5_without_the_papers_max_draws_no_reference(fig5_variants):
    fig = _trajectory_figure(fig5_variants, "Fig. 5")
    assert not [line for line in fig.axes[2].get_lines() if len(line.get_ydata()) == 2]
    assert fig.axes[2].get_yscale() == "log"


@pytest.fixture(scope="module")
def sda10():
    return load_robot("sda10")


def test_plan_figure_one_column_per_group_limits_and_legends_outside(sda10):
    q0, q1 = sda10.pose("home"), sda10.pose("ready")
    traj = plan_synchronized(q0, q1, sda10.limits, accel_scale=0.8)
    fig = plot_trajectory(traj, sda10.limits)
    try:
        moving = [j for j in range(sda10.nv) if abs(q1[j] - q0[j]) > 1e-9]
        groups = {sda10.limits.names[j].split("_joint")[0] for j in moving}
        axes = np.array(fig.axes).reshape(3, len(groups))
        titles = [ax.get_title() for ax in axes[0]]
        assert set(titles) == {
            {"torso": "torso", "arm_left": "left arm", "arm_right": "right arm"}[g] for g in groups
        }
        assert "[rad]" in axes[0, 0].get_ylabel() and "v_max" in axes[1, 0].get_ylabel()
        assert "a_max" in axes[2, 0].get_ylabel() and "[s]" in axes[2, 0].get_xlabel()
        t = np.linspace(0.0, traj.duration, 1000)
        q, v, a = traj.sample(t)
        drawn = 0
        for col in range(len(groups)):
            colours = {}
            for row, (data, scale) in enumerate(
                ((q, 1.0), (v, sda10.limits.v_max), (a, sda10.limits.a_max))
            ):
                joint_lines = [
                    line for line in axes[row, col].get_lines() if len(line.get_ydata()) == len(t)
                ]
                for line in joint_lines:
                    hits = [
                        j
                        for j in moving
                        if np.allclose(
                            line.get_ydata(), data[:, j] / np.broadcast_to(scale, (sda10.nv,))[j]
                        )
                    ]
                    assert hits, line.get_label()
                    colours.setdefault(line.get_label(), line.get_color())
                    assert colours[line.get_label()] == line.get_color()  # same in every row
                if row == 0:
                    drawn += len(joint_lines)
                else:  # the limits at +-1
                    levels = sorted(
                        float(line.get_ydata()[0])
                        for line in axes[row, col].get_lines()
                        if len(line.get_ydata()) == 2
                    )
                    assert -1.0 in levels and 1.0 in levels
                    assert row == 1 or (-0.8 in levels and 0.8 in levels)
            assert len(set(colours.values())) == len(colours)  # distinguishable in a column
        assert drawn == len(moving)  # each moving joint once
        # the same joint of both arms in the same colour
        by_name = {}
        for ax in axes[0]:
            for line in ax.get_lines():
                by_name.setdefault(line.get_label(), set()).add(line.get_color())
        assert all(len(c) == 1 for c in by_name.values())
        _legends_clear_of_axes(fig)
    finally:
        plt.close(fig)


def test_plan_figure_with_torso_and_chosen_joints(sda10):
    q0 = sda10.pose("home")
    q1 = q0.copy()
    q1[[0, 1, 9, 14]] += (0.3, 0.2, -0.3, 0.5)
    traj = plan_synchronized(q0, q1, sda10.limits)
    fig = plot_trajectory(traj, sda10.limits, joints=[0, 1, 9, 14])
    try:
        assert len(fig.axes) == 9
        assert [ax.get_title() for ax in fig.axes[:3]] == ["torso", "left arm", "right arm"]
        labels = [
            [line.get_label() for line in ax.get_lines() if not line.get_label().startswith("_")]
            for ax in fig.axes[:3]
        ]
        assert labels == [["joint_b1"], ["joint_1_s"], ["joint_2_l", "joint_7_t"]]
        _legends_clear_of_axes(fig)
    finally:
        plt.close(fig)
