"""Animations (``saropt render``, ``solve --animate``) and single-run plots of stored runs."""

from __future__ import annotations

import json
import shutil
from dataclasses import replace

import imageio.v3 as iio
import numpy as np
import pytest
import yaml
from conftest import small_scenario
from matplotlib.colors import to_rgb

from saropt.api import run_scenario
from saropt.cli import main
from saropt.metrics import RISE_LEVELS
from saropt.colours import OBSTACLE_COLOUR, ROBOT_COLOURS
from saropt.plots import TAIL_STEPS, certainty_figure, paths_figure, visit_counts
from saropt.render import Animator, ffmpeg_available, gif_palette
from saropt.world.scenario import parse_scenario
from saropt.stored import StoredRun, load_run

# two robots that start close enough for a search conflict, and an error-prone solver:
# the short run has supervisor calls, a failed one among them, and detections
ROBOTS = [{"start": [1, 1], "perception_radius": 3, "eta": 0.1},
          {"start": [3, 2], "perception_radius": 2.5, "eta": 0.4}]
STEPS = 30


def short_data(**over) -> dict:
    data = {"controller": "cooperative", "solver": "local", "steps": STEPS, "robots": ROBOTS,
            "faults": {"solver_error_rate": 0.3}}
    return small_scenario(**{**data, **over})


@pytest.fixture(scope="module")
def stored(tmp_path_factory):
    """A short cooperative run written by ``saropt solve`` (RunRecord kept for comparison)."""
    out = tmp_path_factory.mktemp("run") / "short"
    rec, _ = run_scenario(parse_scenario(short_data(), "short"), out)
    return out, rec


def cli(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def gif_frames(path) -> np.ndarray:
    return iio.imread(path, index=None, plugin="pillow", mode="RGB")


def test_the_short_run_has_what_the_animation_flags(stored):
    run = load_run(stored[0])
    assert run.supervisor_calls and any(c.failed for c in run.supervisor_calls)
    assert run.detections and run.steps == STEPS


# ---------------------------------------------------------------- stored run


def test_stored_run_from_files_equals_the_record(stored):
    out, rec = stored
    a, b = load_run(out), StoredRun.from_record(rec)
    for name in ("obstacles", "initial_certainty", "final_certainty", "positions", "victim_track",
                 "health_track", "certainty_total", "found", "deceased", "conflict"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    np.testing.assert_allclose(a.certainty_percent, b.certainty_percent, rtol=1e-12)
    assert a.sensors == b.sensors and a.detections == b.detections
    assert [c.step for c in a.supervisor_calls] == [c.step for c in b.supervisor_calls]
    assert (a.name, a.controller, a.solver, a.seed, a.steps) == ("small", "cooperative", "local", 5,
                                                                  STEPS)


def test_replayed_maps_give_the_stored_certainty_of_every_step(stored):
    run = load_run(stored[0])
    totals = [float(c.sum()) for c in run.certainty_maps()]
    assert len(totals) == STEPS + 1
    np.testing.assert_allclose(totals, run.certainty_total, rtol=0, atol=1e-9)


def test_scenario_json_is_the_scenario_as_run(stored):
    data = json.loads((stored[0] / "scenario.json").read_text())
    assert parse_scenario(data, "scenario.json") == stored[1].scenario


# ---------------------------------------------------------------- GIF / MP4


@pytest.mark.slow
def test_render_gif_has_one_frame_per_step_and_the_palette_frames(stored, tmp_path, capsys):
    run_dir = stored[0]
    out = tmp_path / "short.gif"
    code, text, err = cli(["render", run_dir, "--out", out, "--fps", 20], capsys)
    assert code == 0, err
    assert str(out) in text and f"{STEPS + 1} frames" in text
    frames = gif_frames(out)
    assert frames.shape[0] == STEPS + 1
    h, w = frames.shape[1:3]
    assert h % 16 == 0 and w % 16 == 0
    assert iio.immeta(out, plugin="pillow")["duration"] == 50
    # the frames read back are the drawn frames mapped to the one palette
    run = load_run(run_dir)
    anim = Animator(run)
    try:
        palette = gif_palette(run, anim)
        maps = list(m.copy() for m in run.certainty_maps())
        for k in (0, 7, STEPS):
            expected = palette.colours[palette.index(anim.frame(k, maps[k]))]
            np.testing.assert_array_equal(frames[k], expected, err_msg=f"frame {k}")
    finally:
        anim.close()
    assert len(palette.colours) <= 255


def test_frames_move_with_the_run(stored):
    """The map strip under each robot and the status line change from step to step."""
    run = load_run(stored[0])
    anim = Animator(run)
    try:
        maps = [m.copy() for m in run.certainty_maps()]
        f0, f1 = anim.frame(0, maps[0]), anim.frame(1, maps[1])
        again = anim.frame(0, maps[0])
    finally:
        anim.close()
    assert (f0 != f1).any()
    np.testing.assert_array_equal(f0, again)  # a frame depends on its step only
    # the map's cells are pasted exactly: the obstacle colour fills every obstacle cell
    c = anim.cell
    x, y = map(int, np.argwhere(run.obstacles)[0])
    lx, ly = run.shape
    row = anim._map_y0 + (ly - 1 - y) * c + c // 2
    col = anim._map_x0 + x * c + c // 2
    np.testing.assert_array_equal(f0[row, col], np.round(np.array(to_rgb(OBSTACLE_COLOUR)) * 255))


@pytest.mark.slow
def test_render_is_deterministic(stored, tmp_path, capsys):
    a, b = tmp_path / "a.gif", tmp_path / "b.gif"
    for p in (a, b):
        assert cli(["render", stored[0], "--out", p, "--quiet"], capsys)[0] == 0
    assert a.read_bytes() == b.read_bytes()


def test_solve_animate_writes_the_gif(tmp_path, capsys):
    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump(short_data(steps=12)))
    out = tmp_path / "out"
    code, text, err = cli(["solve", f, "--out", out, "--animate"], capsys)
    assert code == 0, err
    assert "animation.gif" in text
    assert gif_frames(out / "animation.gif").shape[0] == 13


def test_zero_steps_and_no_victims_give_one_frame(tmp_path, capsys):
    data = short_data(steps=0, victims={"random_count": 0})
    out = tmp_path / "zero"
    run_scenario(parse_scenario(data, "zero"), out)
    assert cli(["render", out, "--quiet"], capsys)[0] == 0
    assert gif_frames(out / "animation.gif").shape[0] == 1


@pytest.mark.skipif(not ffmpeg_available(), reason="imageio-ffmpeg is not installed")
def test_render_mp4_has_one_frame_per_step(stored, tmp_path, capsys):
    import imageio.v2 as iio2

    out = tmp_path / "short.mp4"
    code, _, err = cli(["render", stored[0], "--out", out, "--quiet"], capsys)
    assert code == 0, err
    reader = iio2.get_reader(out, format="FFMPEG")
    try:
        assert reader.count_frames() == STEPS + 1
        assert reader.get_meta_data()["codec"] == "h264"
    finally:
        reader.close()


@pytest.mark.slow
def test_render_a_300_step_default_run(tmp_path, capsys):
    """The default scenario (selfish controller, for speed) over 300 steps: 301 frames, < 10 MB."""
    out = tmp_path / "long"
    code, _, err = cli(["solve", "--steps", 300, "--controller", "selfish", "--out", out,
                        "--quiet", "--no-plots"], capsys)
    assert code == 0, err
    code, _, err = cli(["render", out, "--quiet"], capsys)
    assert code == 0, err
    gif = out / "animation.gif"
    assert gif.stat().st_size < 10e6
    assert gif_frames(gif).shape[0] == 301


# ---------------------------------------------------------------- bad input


def _copy(stored, tmp_path):
    d = tmp_path / "run"
    shutil.copytree(stored[0], d)
    for p in d.glob("animation.*"):
        p.unlink()
    return d


@pytest.mark.parametrize("name", ["metrics.json", "trajectories.csv", "victims.csv",
                                  "timeseries.csv", "final_state.npz", "scenario.json"])
def test_a_missing_file_is_named(stored, tmp_path, capsys, name):
    d = _copy(stored, tmp_path)
    (d / name).unlink()
    code, _, err = cli(["render", d], capsys)
    assert code == 2
    assert err.count("\n") == 1 and str(d / name) in err and "missing" in err


@pytest.mark.parametrize("name, content", [
    ("metrics.json", "{\"steps\": "),
    ("metrics.json", "[1, 2]"),
    ("final_state.npz", "not an archive"),
    ("trajectories.csv", "step,robot,x,y\n0,0,1\n"),
    ("trajectories.csv", "step,robot,x\n0,0,1\n"),
    ("victims.csv", "step,victim,x,y,health\n0,0,1,1,abc\n"),
    ("timeseries.csv", "step,total_certainty,certainty_percent,victims_found,victims_deceased,"
                       "decision_time_s,conflict\n0,1,1,0,0,0,0\n"),
    ("scenario.json", "{\"robots\": [{\"perception_radius\": 3}]}"),
])
def test_a_corrupt_file_is_named(stored, tmp_path, capsys, name, content):
    d = _copy(stored, tmp_path)
    (d / name).write_text(content)
    code, _, err = cli(["render", d], capsys)
    assert code == 2
    assert err.count("\n") == 1 and str(d / name) in err


def test_files_of_another_run_are_caught(stored, tmp_path, capsys):
    d = _copy(stored, tmp_path)
    other = tmp_path / "other"
    run_scenario(parse_scenario(short_data(seed=9), "other"), other, plots=False)
    shutil.copy(other / "trajectories.csv", d / "trajectories.csv")
    code, _, err = cli(["render", d], capsys)
    assert code == 2 and "trajectories.csv" in err and err.count("\n") == 1


@pytest.mark.parametrize("argv, named", [
    (["--fps", "0"], "--fps"),
    (["--fps", "51"], "--fps"),
    (["--fps", "2.5"], "--fps"),
    (["--fps", "ten"], "--fps"),
    (["--format", "avi"], "--format"),
    (["--out", "x.png"], "--out"),
    (["--out", "x.gif", "--format", "mp4"], "--out"),
    (["--out", "no/such/folder/x.gif"], "--out"),
])
def test_bad_flags_are_named(stored, tmp_path, capsys, monkeypatch, argv, named):
    monkeypatch.chdir(tmp_path)
    code, _, err = cli(["render", stored[0], *argv], capsys)
    assert code == 2
    assert err.count("\n") == 1 and named in err


def test_a_missing_run_directory_is_named(tmp_path, capsys):
    code, _, err = cli(["render", tmp_path / "nope"], capsys)
    assert code == 2 and str(tmp_path / "nope") in err and err.count("\n") == 1


# ---------------------------------------------------------------- plots


def _by_gid(ax, gid):
    found = [a for a in ax.get_children() if a.get_gid() == gid]
    assert found, gid
    return found


def test_paths_figure(stored):
    run = load_run(stored[0])
    fig = paths_figure(run)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "x [cell]" and ax.get_ylabel() == "y [cell]"
    lx, ly = run.shape
    for ticks, n in ((ax.get_xticks(), lx), (ax.get_yticks(), ly)):
        inside = ticks[(ticks >= 0) & (ticks <= n - 1)]
        assert len(inside) >= 2 and np.all(inside == np.round(inside))
    assert ax.get_xlim() == (-0.5, lx - 0.5) and ax.get_ylim() == (-0.5, ly - 0.5)
    # obstacles are filled cells: the overlay is opaque exactly on the obstacle cells
    overlay = _by_gid(ax, "obstacles")[0].get_array()
    np.testing.assert_array_equal(overlay[..., 3].T > 0, run.obstacles)
    for i in range(run.n_robots):
        start, end = _by_gid(ax, f"start:{i}")[0], _by_gid(ax, f"end:{i}")[0]
        # exactly on the cells: no offsets
        np.testing.assert_array_equal([start.get_xdata()[0], start.get_ydata()[0]],
                                      run.positions[0, i])
        np.testing.assert_array_equal([end.get_xdata()[0], end.get_ydata()[0]],
                                      run.positions[-1, i])
        assert start.get_marker() == "o" and end.get_marker() == "o"
        assert to_rgb(start.get_markerfacecolor()) == (1.0, 1.0, 1.0)
        assert to_rgb(start.get_markeredgecolor()) == to_rgb(ROBOT_COLOURS[i])
        assert to_rgb(end.get_markerfacecolor()) == to_rgb(ROBOT_COLOURS[i])
        segs = _by_gid(ax, f"path:{i}")[0].get_segments()
        np.testing.assert_array_equal(np.vstack([segs[0][:1]] + [s[1:] for s in segs]),
                                      run.positions[:, i])
    # victims: found ones ringed where they were first detected, annotated with that step
    first = run.first_detections()
    rings = _by_gid(ax, "victims:found")[0].get_offsets()
    assert {tuple(c) for c in np.asarray(rings)} == {
        tuple(map(float, run.victim_track[d.step, v])) for v, d in first.items()}
    assert len(_by_gid(ax, "victims")[0].get_offsets()) == run.n_victims
    notes = sorted(int(t.get_text()) for t in ax.texts if t.get_text().isdigit())
    assert notes == sorted(d.step for d in first.values())
    legend = fig.legends[0]
    labels = [t.get_text() for t in legend.get_texts()]
    assert "a1 (r_p 3, eta 0.1)" in labels
    # the legend draws start and end as the plot does: hollow start, filled end
    by_label = dict(zip(labels, legend.legend_handles))
    start_h = next(h for lbl, h in by_label.items() if lbl.startswith("hollow: start"))
    end_h = next(h for lbl, h in by_label.items() if lbl.startswith("filled: end"))
    assert to_rgb(start_h.get_markerfacecolor()) == (1.0, 1.0, 1.0)
    assert to_rgb(end_h.get_markerfacecolor()) != (1.0, 1.0, 1.0)
    assert any(lbl.startswith("ring: found") for lbl in labels)


def _paths_ax(run):
    return paths_figure(run).axes[0]


def _long(run: StoredRun) -> StoredRun:
    """``run`` walked there, back and there again: a legal run of 3 * STEPS steps."""
    pos = np.concatenate([run.positions, run.positions[::-1][1:], run.positions[1:]])
    steps = len(pos) - 1
    pad = np.full(steps - run.steps, 1)
    return replace(run, steps=steps, positions=pos,
                   found=np.concatenate([run.found, pad * run.found[-1]]),
                   certainty_percent=np.concatenate([run.certainty_percent,
                                                     pad * run.certainty_percent[-1]]))


def test_paths_fade_from_pale_to_full_colour_with_a_time_key(stored):
    run = load_run(stored[0])
    fig = paths_figure(run)
    colours = _by_gid(fig.axes[0], "path:0")[0].get_colors()
    assert len(colours) == STEPS and colours[0][:3].sum() > colours[-1][:3].sum()
    np.testing.assert_allclose(colours[-1][:3], to_rgb(ROBOT_COLOURS[0]))
    key = next(a for a in fig.axes if a.get_gid() == "time_key")
    assert key.get_xlim() == (0, STEPS)


def test_a_long_run_draws_its_last_steps_beside_a_coverage_map(stored):
    long = _long(load_run(stored[0]))
    assert long.steps > TAIL_STEPS
    fig = paths_figure(long)
    segs = _by_gid(fig.axes[0], "path:0")[0].get_segments()
    assert len(segs) == TAIL_STEPS
    np.testing.assert_array_equal(segs[-1][1], long.positions[-1, 0])
    key = next(a for a in fig.axes if a.get_gid() == "time_key")
    assert key.get_xlim() == (long.steps - TAIL_STEPS, long.steps)
    visits = visit_counts(long)
    assert visits.sum() == (long.steps + 1) * long.n_robots
    x, y = long.positions[0, 0]
    assert visits[x, y] == int(((long.positions[:, :, 0] == x)
                                & (long.positions[:, :, 1] == y)).sum())
    image = next(a for ax in fig.axes for a in ax.get_images() if a.get_gid() == "visits")
    np.testing.assert_array_equal(image.get_array().T, visits)


def test_certainty_figure(stored):
    run = load_run(stored[0])
    fig = certainty_figure(run)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "time step k" and "certainty" in ax.get_ylabel()
    assert ax.get_ylim() == (0, 100)
    curve = _by_gid(ax, "certainty")[0]
    np.testing.assert_allclose(curve.get_ydata(), run.certainty_percent)
    for lvl in RISE_LEVELS:
        line = _by_gid(ax, f"rise:{lvl}")[0]
        assert tuple(line.get_ydata()) == (lvl, lvl)
    rise = run.rise_times()
    notes = {t.get_text() for t in ax.texts}
    for lvl in RISE_LEVELS:
        t = rise[str(lvl)]
        assert (f"{lvl} %: k = {t}" if t is not None else f"{lvl} %: not reached") in notes
    dets = _by_gid(ax, "detections")[0]
    first = run.first_detections().values()
    assert sorted(np.asarray(dets.get_offsets())[:, 0]) == sorted(d.step for d in first)
    assert dets.get_paths()[0].vertices.shape == _by_gid(_paths_ax(run), "victims")[0] \
        .get_paths()[0].vertices.shape  # the same star as in paths.png
    calls = np.concatenate([a.get_xdata() for a in _by_gid(ax, "supervisor_calls")])
    assert sorted(calls) == sorted(c.step for c in run.supervisor_calls)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("failed supervisor call" in lbl for lbl in labels)


def test_solve_writes_the_plots_drawn_from_the_record(stored):
    for name in ("paths.png", "certainty.png"):
        data = (stored[0] / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n"
        img = iio.imread(stored[0] / name)
        assert img.shape[0] > 300 and img.shape[1] > 500
