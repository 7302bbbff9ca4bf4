"""Phase portraits: the figure's content read back through matplotlib objects (labels, the
slice values, the shaded {W <= l}, the legend outside the axes, the aspect rule, exact set
edges as vector paths), --axes parsing, --method on every plotting command, and the kept
prefix of escaping trajectories in the drawing."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgba
from matplotlib.patches import PathPatch

import symbarrier
import symbarrier.plotting as plot_pkg
from symbarrier.cli import build_parser, main
from symbarrier.errors import UsageError
from symbarrier.model.loader import load_model
from symbarrier.plotting import parse_axes, phase_figure, plot_phase
from symbarrier.plotting.phase import FAR, GREEN, ORANGE, SHADE, _cut_far
from symbarrier.simulation import simulate
from symbarrier.synth.samplers import seed_states
from symbarrier.system.closed_loop import build_closed_loop

from .conftest import DATA, MODELS

BALLS = MODELS / "examples" / "polynomial_balls.yaml"      # 2 states, balls, equal spans
CARTPOLE = MODELS / "benchmarks" / "cartpole_tanh.yaml"    # 4 states, unequal spans
DUFFING = DATA / "duffing_escape.yaml"                     # finite-escape trajectories


def _traces(path, count=6, method="rk4", horizon=2.0):
    spec = load_model(path)
    x0 = seed_states(spec, count, np.random.default_rng(0))
    return spec, simulate(build_closed_loop(spec), x0, horizon, 0.1, method)


def _drawn(fig):
    FigureCanvasAgg(fig).draw()
    return fig.axes[0]


def _text(fig) -> str:
    return "\n".join(t.get_text() for t in fig.texts)


def _patches(ax, color):
    return [p for p in ax.patches if isinstance(p, PathPatch)
            and np.allclose(p.get_facecolor()[:3], to_rgba(color)[:3])]


def test_two_state_figure_shading_legend_aspect_and_circle():
    """polynomial_balls with W = x1^2 + x2^2, l = 1: labels, {W <= l} filled in its colour,
    the legend right of the axes, equal aspect (spans 6 and 6), X0 drawn as a circle of the
    model's radius 0.6, and the caption about trajectories that start outside {W <= l}."""
    spec, tr = _traces(BALLS)
    fig = phase_figure(spec, tr, w_function=lambda X: X[0] ** 2 + X[1] ** 2, level=1.0)
    ax = _drawn(fig)
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("x1", "x2")
    shaded = [c for c in ax.collections if len(c.get_facecolor())
              and np.allclose(c.get_facecolor()[0][:3], to_rgba(SHADE)[:3])]
    assert shaded and len(shaded[0].get_paths()[0].vertices) > 10
    legend, box = ax.get_legend().get_window_extent(), ax.get_window_extent()
    assert legend.x0 >= box.x1                     # the legend is outside the data
    assert ax.get_aspect() == 1.0
    (x0_patch,) = _patches(ax, GREEN)
    ext = x0_patch.get_path().get_extents()
    assert ext.width == pytest.approx(1.2) and ext.height == pytest.approx(1.2)
    assert "starts outside {W ≤ l} may enter U" in _text(fig)
    assert "Slice" not in _text(fig)               # nothing is sliced in 2-D


def test_cartpole_pole_angle_slice_values_and_projection_note():
    """--axes theta,omega on the 4-state cart-pole: the axes are the pole's states, the
    caption names the slice values of x and v and says the traces are projected; the spans
    (0.42 and 4) differ by more than 3, so the aspect is free."""
    spec, tr = _traces(CARTPOLE, 3)
    dims = parse_axes(spec.states, "theta,omega")
    assert dims == (2, 3)
    fig = phase_figure(spec, tr, dims=dims)
    ax = _drawn(fig)
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("theta", "omega")
    assert "Slice at x = 0, v = 0" in _text(fig) and "projected onto (theta, omega)" in _text(fig)
    assert ax.get_aspect() == "auto"
    (x0_patch,) = _patches(ax, GREEN)                  # the X0 box cut as a rectangle
    ext = x0_patch.get_path().get_extents()
    assert (ext.x0, ext.x1, ext.y0, ext.y1) == pytest.approx((-0.05, 0.05, -0.1, 0.1))


@pytest.mark.parametrize("text, dims", [("theta,omega", (2, 3)), ("3, 0", (3, 0)),
                                        ("x,2", (0, 2)), (None, (0, 1))])
def test_parse_axes_names_and_indices(text, dims):
    assert parse_axes(("x", "v", "theta", "omega"), text) == dims


@pytest.mark.parametrize("text, fragment", [("theta,foo", "unknown state 'foo'"),
                                            ("theta", "two states separated by a comma"),
                                            ("x,x", "two different states"),
                                            ("0,4", "unknown state '4'")])
def test_parse_axes_errors_name_the_option_and_the_states(text, fragment):
    with pytest.raises(UsageError) as err:
        parse_axes(("x", "v", "theta", "omega"), text)
    assert str(err.value).startswith("--axes") and fragment in str(err.value)
    assert "x, v, theta, omega" in str(err.value)


def test_cli_bad_axes_and_bad_suffix_exit_2_before_simulating(tmp_path, capsys, monkeypatch):
    def boom(*a, **k):
        raise AssertionError("simulated before the options were checked")
    import symbarrier.api  # noqa: F401  (loaded first: no module binds the patched name)
    monkeypatch.setattr("symbarrier.simulation.simulate", boom)   # cmd_simulate looks it up
    png = str(tmp_path / "p.png")
    assert main(["simulate", str(CARTPOLE), "--plot", png, "--axes", "theta,foo"]) == 2
    err = capsys.readouterr().err
    assert "--axes" in err and "'foo'" in err and "x, v, theta, omega" in err
    assert main(["simulate", str(CARTPOLE), "--plot", str(tmp_path / "p.jpg")]) == 2
    assert ".png, .svg, .pdf" in capsys.readouterr().err
    assert main(["simulate", str(CARTPOLE), "--axes", "x,v"]) == 2     # --axes without --plot
    assert "--axes is only used with --plot" in capsys.readouterr().err
    assert main(["simulate", str(DATA / "finite_escape.yaml"), "--plot", png]) == 2
    assert "needs two states" in capsys.readouterr().err
    monkeypatch.undo()
    assert main(["verify", str(CARTPOLE), "--method", "rk4"]) == 2   # verify draws only
    assert "--method is only used with --plot" in capsys.readouterr().err
    assert not (tmp_path / "p.png").exists()


def test_vector_output_has_path_elements_and_no_image(tmp_path):
    """.svg: the sets, the level set and the traces are <path> elements, nothing is an
    embedded raster <image>; .pdf is a PDF."""
    spec, tr = _traces(BALLS, 3)
    W = lambda X: X[0] ** 2 + X[1] ** 2  # noqa: E731
    svg = plot_phase(spec, tr, tmp_path / "p.svg", w_function=W, level=1.0).read_text()
    assert svg.count("<path") > 20 and "<image" not in svg
    pdf = plot_phase(spec, tr, tmp_path / "p.pdf", w_function=W, level=1.0)
    assert pdf.read_bytes().startswith(b"%PDF")


def test_witness_is_drawn_highlighted():
    spec, _ = _traces(BALLS, 1)
    t = np.linspace(0, 1, 11)
    states = np.stack([0.2 + 2 * t, 0.1 + 2.1 * t], axis=1)       # X0 centre towards U
    fig = phase_figure(spec, None, witness=(t, states))
    ax = _drawn(fig)
    thick = [ln for ln in ax.lines if ln.get_color() == ORANGE and ln.get_linewidth() > 2]
    assert len(thick) == 1 and np.allclose(thick[0].get_xydata(), states)
    assert any("witness" in t.get_text() for t in ax.get_legend().get_texts())
    assert "reaches U" in _text(fig)


def test_escaping_traces_are_drawn_up_to_the_escape():
    """Duffing with escapes: every finite point of every trace up to the escape is on the
    drawn line (the line is cut only where it is FAR spans outside the view)."""
    spec, tr = _traces(DUFFING, 8, "cvodes", 10.0)
    assert tr.escaped().sum() >= 3
    ax = _drawn(phase_figure(spec, tr))
    line = ax.lines[0].get_xydata()
    pts = np.transpose(tr.states, (0, 2, 1)).reshape(-1, 2)
    near = pts[np.all(np.abs(pts) < 50, axis=1)]         # inside the FAR box
    drawn = {tuple(p) for p in line[np.all(np.isfinite(line), axis=1)]}
    assert {tuple(p) for p in near} <= drawn


def test_cut_far_stays_on_the_segment():
    lo, hi = np.array([0.0, 0.0]), np.array([1.0, 1.0])
    x, y = _cut_far(np.array([0.5, 2.0, 1e11, np.nan]), np.array([0.5, 0.5, 1e11, np.nan]),
                    lo, hi)
    assert x[:2].tolist() == [0.5, 2.0] and len(x) == 3
    assert x[2] == pytest.approx(1 + FAR) and np.isclose((y[2] - 0.5) / (x[2] - 2.0),
                                                         (1e11 - 0.5) / (1e11 - 2.0))


@pytest.mark.parametrize("command", ["simulate", "verify", "plot"])
def test_every_plotting_command_takes_method_and_axes(command):
    args = build_parser().parse_args([command, "M.yaml", *(["C.json"] if command == "plot"
                                                           else []),
                                      *(["--out", "p.png"] if command == "plot" else []),
                                      "--method", "rk4", "--axes", "x1,x2"])
    assert (args.method, args.axes) == ("rk4", "x1,x2")


@pytest.fixture(scope="module")
def balls_certificate(tmp_path_factory):
    out = tmp_path_factory.mktemp("cert") / "c.json"
    cert = symbarrier.verify(BALLS, certificate=str(out))
    assert cert.safe
    return out


@pytest.mark.parametrize("method, used", [("rk4", "rk4"), ("cvodes", "cvodes-adams")])
def test_plot_and_verify_plot_use_the_method_and_axes(balls_certificate, tmp_path,
                                                      monkeypatch, method, used):
    seen = []
    real = plot_pkg.plot_phase
    monkeypatch.setattr(plot_pkg, "plot_phase",
                        lambda spec, tr, out, **kw: seen.append((tr.method, kw["dims"]))
                        or real(spec, tr, out, **kw))
    common = ["--method", method, "--axes", "x2,x1"]
    assert main(["plot", str(BALLS), str(balls_certificate), "--out",
                 str(tmp_path / "p.svg"), *common]) == 0
    assert main(["verify", str(BALLS), "--plot", str(tmp_path / "v.png"), *common]) == 0
    assert main(["simulate", str(BALLS), "--traces", "3", "--plot", str(tmp_path / "s.png"),
                 *common]) == 0
    assert seen == [(used, (1, 0))] * 3
    assert (tmp_path / "p.svg").stat().st_size > 10_000


def test_witness_hook_reads_times_and_states_of_a_certificate_witness():
    """The falsified runs' hook (cli._witness_pair): ``cert.witness`` with ``times`` and
    ``states`` (``states[k] = x(times[k])``), as an object or a mapping; none without."""
    from types import SimpleNamespace

    from symbarrier.cli import _witness_pair
    times, states = (0.0, 0.5, 1.0), ((0.2, 0.1), (1.0, 1.0), (2.1, 2.2))
    for w in (SimpleNamespace(times=times, states=states), {"times": times, "states": states},
              {"times": times, "trajectory": states}):
        t, S = _witness_pair(SimpleNamespace(witness=w))
        assert t.tolist() == list(times) and S.shape == (3, 2) and S[-1].tolist() == [2.1, 2.2]
    assert _witness_pair(SimpleNamespace(witness=None)) is None
    assert _witness_pair(SimpleNamespace()) is None


def test_inequality_set_is_contoured_with_interpolated_edges(write_yaml):
    """A set without an exact slice (inequalities) is filled by contouring its margin
    max_k g_k at 0: the edge of the disc x1^2 + x2^2 <= 0.25 is within 0.002 of radius 0.5
    (measured 1.4e-4; the grid step is 0.023, and the membership mask's edge is off by 0.011)."""
    path = write_yaml("""\
symbarrier: 1
states: [x1, x2]
dynamics: {x1: -x1, x2: -x2}
sets:
  initial: {box: {x1: [1, 2], x2: [1, 2]}}
  unsafe: {inequalities: ["x1^2 + x2^2 <= 0.25"]}
  domain: {box: {x1: [-3, 3], x2: [-3, 3]}}
""")
    spec = load_model(path)
    ax = _drawn(phase_figure(spec, None))
    red = [c for c in ax.collections if len(c.get_facecolor())
           and np.allclose(c.get_facecolor()[0][:3], to_rgba("#d62728")[:3])]
    (verts,) = [p.vertices for c in red for p in c.get_paths() if len(p.vertices)]
    r = np.linalg.norm(verts, axis=1)
    assert np.abs(r - 0.5).max() < 0.002
