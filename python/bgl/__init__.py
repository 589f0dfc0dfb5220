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

__all__ = ["Model", "ModelError", "Run", "load"]
