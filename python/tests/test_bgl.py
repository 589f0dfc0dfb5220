"""The Python module against the command line: the same core, so the same numbers (to the
12 digits the CLI's CSV keeps), the same equations, and errors with their codes."""
import csv
import json
import io
import os
import subprocess
import threading
from pathlib import Path

import numpy as np
import pytest

import bgl

ROOT = Path(__file__).resolve().parents[2]
BGL = os.environ.get("BGL_BIN", str(ROOT / "target" / "debug" / "bgl"))


def cli(*args):
    out = subprocess.run([BGL, *args], cwd=ROOT, capture_output=True, text=True, check=True)
    return out.stdout


def cli_run(*args):
    rows = list(csv.reader(io.StringIO(cli("simulate", *args))))
    header, values = rows[0], np.array([[float(v) for v in r] for r in rows[1:]])
    return header, values


def assert_same_run(run, header, values):
    assert ["time"] + run.names == header
    assert len(run) == len(values)
    # The CSV keeps twelve significant digits.
    np.testing.assert_allclose(run.time, values[:, 0], rtol=1e-11, atol=0)
    for j, name in enumerate(run.names, start=1):
        column = run[name]
        assert isinstance(column, np.ndarray) and column.dtype == np.float64
        scale = max(np.abs(values[:, j]).max(), 1e-300)
        np.testing.assert_allclose(column, values[:, j], rtol=1e-11, atol=1e-11 * scale)


@pytest.mark.parametrize("example", ["landing_gear", "arresting_gear", "sma_actuator"])
def test_runs_equal_the_command_line(example):
    path = ROOT / "examples" / f"{example}.bgl"
    m = bgl.load(str(path))
    assert_same_run(m.simulate(), *cli_run(str(path)))


def test_parameters_set_change_the_run_as_set_does_on_the_command_line():
    path = ROOT / "examples" / "arresting_gear.bgl"
    m = bgl.load(str(path))
    assert m.parameters["v0"] == 250.0
    m.set(v0=200, M=180)
    assert m.parameters["v0"] == 200.0
    run = m.simulate(stop=4, interval=0.01, rtol=1e-8)
    header, values = cli_run(str(path), "--set", "v0=200", "--set", "M=180",
                             "--stop", "4", "--interval", "0.01", "--rtol", "1e-8")
    assert_same_run(run, header, values)
    # The speed at the start is what was set.
    assert run["F1"][0] == pytest.approx(200.0)


def test_equations_are_the_command_lines():
    path = str(ROOT / "examples" / "landing_gear.bgl")
    m = bgl.load(path)
    assert m.equations("campg") == cli("equations", path, "--style", "campg")
    assert "dP5 = Q2/C2 + P12*R8/I12 - SE4 - P5*R8/I5 - Q9/C9" in m.equations("campg")
    with pytest.raises(ValueError):
        m.equations("latex")


def test_model_errors_carry_their_codes_and_spans():
    text = "model M\n  I m(I = 1);\n  1 j;\n  bond j -> mass;\n  bond j -> m;\nend M;\n"
    with pytest.raises(bgl.ModelError) as caught:
        bgl.Model(text, name="typo.bgl")
    e = caught.value
    assert e.code == "E0301", str(e)
    assert "mass" in str(e) and "typo.bgl" in str(e)
    file, start, end = e.spans[0]
    assert file == "typo.bgl" and text[start:end] == "mass"
    m = bgl.Model("model N\n  I m(I = 1, p0 = 1);\n  R r(R = 1);\n  1 j;\n  bond j -> m;\n  bond j -> r;\nend N;\n")
    with pytest.raises(bgl.ModelError) as caught:
        m.set(nope=1)
    assert caught.value.code == "E0601"


def test_deep_expressions_run_within_pythons_stack_and_deeper_ones_are_refused():
    """Python's thread has an ordinary stack: an expression as deep as bgl reads runs
    (the same numbers as the CLI's), and a deeper one is a syntax error, not a crash."""
    def model(law):
        return f"model Deep\n  Se s(e = {law}); R r(R = 1);\n  bond s -> r;\n  output Real i = r.f;\nend Deep;\n"
    within = model("+".join(["time"] * 3990))
    run = bgl.Model(within).simulate()
    np.testing.assert_allclose(run["i"], 3990 * run.time, rtol=1e-12)
    with pytest.raises(bgl.ModelError) as caught:
        bgl.Model(model("+".join(["time"] * 100_000)))
    assert caught.value.code == "E0101"


def test_runs_in_threads_equal_runs_in_turn():
    """The interpreter is released while the solver runs: two threads each simulate a
    model of their own, and each gets what it gets alone."""
    path = str(ROOT / "examples" / "arresting_gear.bgl")
    models = [bgl.load(path), bgl.load(path)]
    models[1].set(v0=200)
    alone = [m.simulate(rtol=1e-9)["E4"] for m in models]
    together = [None, None]

    def work(k):
        together[k] = models[k].simulate(rtol=1e-9)["E4"]

    threads = [threading.Thread(target=work, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for a, b in zip(alone, together):
        np.testing.assert_array_equal(a, b)
    assert not np.array_equal(alone[0], alone[1])


def cli_sweep(*args):
    rows = list(csv.reader(io.StringIO(cli("sweep", *args))))
    return rows[0], rows[1:]


def test_a_sweep_equals_the_command_lines():
    path = str(ROOT / "examples" / "arresting_gear.bgl")
    m = bgl.load(path)
    table = m.sweep({"v0": [200, 250], "M": "150,180"}, summary=["max:E4", "max:Q11"], stop=4)
    header, rows = cli_sweep(path, "--set", "v0=200,250", "--set", "M=150,180",
                             "--summary", "max:E4,max:Q11", "--stop", "4")
    assert list(table) == ["run", "v0", "M", "max:E4", "max:Q11"]
    np.testing.assert_array_equal(table["run"], np.arange(4))
    for name in ["v0", "M", "max:E4", "max:Q11"]:
        expected = np.array([float(r[header.index(name)]) for r in rows])
        np.testing.assert_allclose(table[name], expected, rtol=1e-11)


def test_a_sweep_on_a_dask_cluster_equals_the_sweep_here():
    distributed = pytest.importorskip("distributed")
    path = str(ROOT / "examples" / "arresting_gear.bgl")
    m = bgl.load(path)
    m.set(K1=4000)  # a value set on the model reaches the workers
    grid = {"v0": "150:300:4", "M": [150, 180, 210]}
    here = m.sweep(grid, summary=["max:E4", "final:Q1"], stop=3)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            there = m.sweep(grid, summary=["max:E4", "final:Q1"], stop=3, client=client)
    assert list(there) == list(here)
    for name in here:
        np.testing.assert_array_equal(there[name], here[name])
    assert len(here["run"]) == 12
    nominal = bgl.load(path).sweep(grid, summary=["max:E4"], stop=3)
    assert not np.array_equal(nominal["max:E4"], here["max:E4"])


def test_swept_values_replace_those_set_on_the_model():
    m = bgl.load(str(ROOT / "examples" / "arresting_gear.bgl"))
    m.set(v0=200)
    table = m.sweep({"v0": [150, 300]}, summary=["max:F1"], stop=0.1)
    np.testing.assert_allclose(table["max:F1"], [150.0, 300.0], rtol=1e-12)


def test_linear_and_transfer_functions():
    path = str(ROOT / "examples" / "mass_spring_damper.bgl")
    m = bgl.load(path)
    lin = m.linear()
    expected = __import__("json").loads(cli("linear", path, "--format", "json"))
    for name in "ABCD":
        np.testing.assert_array_equal(lin[name], np.array(expected[name]))
    assert lin["states"] == expected["states"] and lin["inputs"] == expected["inputs"]
    # A mass on a spring and a damper: H(s) = (1/m) / (s^2 + (b/m) s + k/m).
    p = m.parameters
    h = m.tf("force.e", "spring.q")
    np.testing.assert_allclose(h["denominator"], [1, p["b"] / p["m"], p["k"] / p["m"]], rtol=1e-12)
    np.testing.assert_allclose(h["numerator"], [1 / p["m"]], rtol=1e-12)
    np.testing.assert_allclose(sorted(h["poles"], key=lambda z: z.imag),
                               sorted(np.roots(h["denominator"]), key=lambda z: z.imag), rtol=1e-10)
    assert h["gain"] == pytest.approx(1 / p["k"])
    with pytest.raises(KeyError):
        m.tf("nothing", "spring.q")


def test_a_transfer_function_of_too_many_states_is_refused(tmp_path):
    # Its cost grows as n^4: a 201-mass chain (402 states) is past the 400 bgl takes,
    # the same bound as `bgl tf` (it ran unbounded from Python).
    lines = ["model Chain", "  Se drive(e = 1);", "  C ground(C = 1);"]
    for i in range(1, 202):
        lines += [f"  1 v{i}; I m{i}(I = 1); bond v{i} -> m{i};"]
    for i in range(1, 201):
        lines += [f"  C s{i}(C = 1); 0 f{i}; bond v{i} -> f{i}; bond f{i} -> v{i + 1}; bond f{i} -> s{i};"]
    lines += ["  bond drive -> v1; bond v201 -> ground;", "end Chain;"]
    path = tmp_path / "chain.bgl"
    path.write_text("\n".join(lines) + "\n")
    m = bgl.load(str(path))
    with pytest.raises(ValueError, match="402 states, more than the 400"):
        m.tf("drive.e", "m201.p")


def test_a_dae_is_linearised_at_its_steady_state():
    # An orifice (K Q^2) and a pipe (R Q) in series make a nonlinear loop: a DAE, its
    # unknown eliminated at the point. At the steady state the outflow is the feed, 0.01,
    # and the pole is -(rho g / A) / (2 K Q + R).
    path = str(ROOT / "tests" / "data" / "models" / "drain.bgl")
    m = bgl.load(path)
    m.set(Qin=0.01)
    lin = m.linear(at="steady")
    expected = json.loads(cli("linear", path, "--at", "steady", "--set", "Qin=0.01", "--format", "json"))
    for name in "ABCD":
        np.testing.assert_array_equal(lin[name], np.array(expected[name]))
    pole = -(1000 * 9.81 / 0.5) / (2 * 4e7 * 0.01 + 2e5)
    np.testing.assert_allclose(lin["A"], [[pole]], rtol=1e-9)


def test_a_model_draws_itself_for_jupyter():
    import xml.etree.ElementTree as ET

    m = bgl.load(str(ROOT / "examples" / "landing_gear.bgl"))
    svg = ET.fromstring(m._repr_svg_())
    assert svg.tag.endswith("svg")
    texts = [t.text for t in svg.iter() if t.tag.endswith("text") and t.text]
    assert "I" in " ".join(texts)


SVG = "{http://www.w3.org/2000/svg}"


def svg_texts(svg):
    import xml.etree.ElementTree as ET

    return [t.text.strip() for t in ET.fromstring(svg).iter(SVG + "text") if t.text]


def test_a_run_draws_its_columns_as_svg():
    """The plot's data lines are the run's columns: each line draws the pixels of an
    affine map of the column against time (points are rounded to whole pixels, and a
    column of pixels keeps its first, last, lowest and highest point), with the caption
    and units of `bgl simulate --plot`."""
    import xml.etree.ElementTree as ET

    m = bgl.load(ROOT / "examples" / "arresting_gear.bgl")
    r = m.simulate()
    svg = r.plot(["THETA", "Q4+Q9"])
    texts = svg_texts(svg)
    assert "THETA [deg]" in texts and "Q4, Q9 [ft]" in texts
    lines = [
        np.array([[float(v) for v in p.split(",")] for p in line.get("points").split()])
        for line in ET.fromstring(svg).iter(SVG + "polyline")
    ]
    data = [line for line in lines if 100 < len(line) <= min(4 * 900, len(r))]
    assert len(data) == 3
    for line, name in zip(data, ["THETA", "Q4", "Q9"]):
        t, y = r.time, r[name]
        # The map, from the line's ends in time and its extremes in value (kept, as the
        # first, last, lowest and highest points of their columns); pixels run down.
        ax = (line[-1, 0] - line[0, 0]) / (t[-1] - t[0])
        ay = (line[:, 1].min() - line[:, 1].max()) / (y.max() - y.min())
        px = np.round(line[0, 0] + ax * (t - t[0]))
        py = line[:, 1].max() + ay * (y - y.min())
        # Each column of pixels spans what the rows there span, to a pixel (a row at a
        # column's edge may round into its neighbour).
        for c in np.unique(line[:, 0]):
            drawn = line[line[:, 0] == c, 1]
            rows = py[np.abs(px - c) <= 1]
            assert rows.min() - 1 <= drawn.min() and drawn.max() <= rows.max() + 1, name
            here, near = py[px == c], line[np.abs(line[:, 0] - c) <= 1, 1]
            if len(here):
                assert near.min() - 1 <= here.min() and here.max() <= near.max() + 1, name
    assert r._repr_svg_().startswith("<svg")
    with pytest.raises(KeyError):
        r.plot(["nothing"])
    assert m.graph().startswith("<svg") and m._repr_svg_() == m.graph()


def test_equations_show_as_latex_in_sympys_hand():
    """Each state equation in the LaTeX is sympy's printing of the CLI's equation, and
    sympy reads the CLI's equations as the mass-spring-damper's own: p' = F - k q - b p/m,
    q' = p/m."""
    import sympy

    m = bgl.load(ROOT / "examples" / "mass_spring_damper.bgl")
    latex = m._repr_latex_()
    assert latex.startswith("$$\\begin{aligned}") and latex.endswith("\\end{aligned}$$")
    eqs = json.loads(cli("equations", "examples/mass_spring_damper.bgl", "--format", "json"))
    names = {i: sympy.Symbol(n) for i, n in eqs["identifiers"].items()}
    p, q, F, k, b, mass = (sympy.Symbol(n) for n in ["mass.p", "spring.q", "F", "k", "b", "m"])
    expected = {"mass.p": F - k * q - b * p / mass, "spring.q": p / mass}
    for e in eqs["equations"]:
        rhs = sympy.sympify(e["sympy"], locals=names)
        assert sympy.simplify(rhs - expected[e["state"]]) == 0
        line = f"\\dot{{{sympy.latex(sympy.Symbol(e['state']))}}} &= {sympy.latex(rhs)}"
        assert line in latex


def reference_table():
    """tests/data/reference/arresting_gear.md: quantity -> values at v0 = 200, 250, 300."""
    table = {}
    for line in (ROOT / "tests" / "data" / "reference" / "arresting_gear.md").read_text().splitlines():
        cells = [c.strip() for c in line.split("|") if c.strip()]
        if line.startswith("| ") and len(cells) == 5 and cells[0] != "quantity" and not cells[0].startswith("-"):
            table[cells[0].split()[0]] = [float(c) for c in cells[1:4]]
    return table


def test_the_notebook_reproduces_table_2_and_draws_figures_9_to_11(monkeypatch):
    """examples/arresting_gear.ipynb, its code cells run in order as Jupyter would: its
    Table 2 equals the independent reconstruction (scipy) to its printed digits (1e-3
    relative, or half the last digit printed), and its figures have the seed's curves."""
    notebook = json.loads((ROOT / "examples" / "arresting_gear.ipynb").read_text())
    monkeypatch.chdir(ROOT / "examples")
    namespace = {}
    for cell in notebook["cells"]:
        if cell["cell_type"] == "code":
            exec("".join(cell["source"]), namespace)
    table = namespace["table"]
    reference = reference_table()
    assert len(reference) == 9
    for quantity, values in reference.items():
        stat = "final" if quantity in ("Q1", "THETA", "F1") else "max"
        np.testing.assert_allclose(table[f"{stat}:{quantity}"], values, rtol=1e-3, atol=0.005)
    for figure, captions in [
        ("figure_9", ["THETA [deg]", "Q4, Q9 [ft]"]),
        ("figure_10", ["Q11 [ft]"]),
        ("figure_11", ["E13 [lb]"]),
    ]:
        texts = svg_texts(namespace[figure]._repr_svg_())
        assert all(c in texts for c in captions), (figure, texts)


def test_an_elements_argument_is_set_and_swept_as_on_the_command_line():
    path = str(ROOT / "examples" / "mass_spring_damper.bgl")
    m = bgl.load(path)
    m.set(**{"spring.C": 0.01})
    assert m.parameters["spring.C"] == 0.01
    run = m.simulate(stop=2)
    assert_same_run(run, *cli_run(path, "--set", "spring.C=0.01", "--stop", "2"))
    table = m.sweep({"mass.I": [1, 4]}, summary=["final:spring.q"], stop=2)
    header, rows = cli_sweep(path, "--set", "spring.C=0.01", "--set", "mass.I=1,4",
                             "--summary", "final:spring.q", "--stop", "2")
    expected = np.array([float(r[header.index("final:spring.q")]) for r in rows])
    np.testing.assert_allclose(table["final:spring.q"], expected, rtol=1e-11)
