"""bgl: bond-graph modelling and simulation, from Python.

    import bgl
    m = bgl.load("examples/arresting_gear.bgl")
    m.set(v0=200)
    r = m.simulate(stop=4)
    r.time, r["E4"]          # numpy arrays

Errors in a model raise `bgl.ModelError`, whose message is the diagnostic and whose
`code` is its code (`E0401`).
"""

from ._bgl import Model, ModelError, Run, load


class Figure:
    """An SVG picture that Jupyter shows: a run's plot (`r.plot(["E4"])`) or a model's
    bond graph (`m.graph()`)."""

    def __init__(self, svg):
        self.svg = svg

    def _repr_svg_(self):
        return self.svg

    def save(self, path):
        with open(path, "w") as f:
            f.write(self.svg)


__all__ = ["Figure", "Model", "ModelError", "Run", "load"]
