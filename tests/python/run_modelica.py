"""Simulates a Modelica file with rumoca, writing the columns given (the states and outputs
of `bgl simulate`) at the model's output times as CSV.

    python run_modelica.py MODEL.mo OUT.csv COLUMNS START STOP INTERVAL [NAME=VALUE ...]

Exits 3 where rumoca parses the model but cannot simulate it (saying why on standard
error), 1 where it cannot even parse it.
"""
import sys

import numpy as np
import rumoca as rm


def main(argv):
    path, out, columns, start, stop, interval, *sets = argv
    params = {k: float(v) for k, v in (s.split("=", 1) for s in sets)}
    columns = columns.split(",")
    start, stop, interval = float(start), float(stop), float(interval)
    text = open(path).read()
    name = next(line.split()[1] for line in text.splitlines() if line.startswith("model "))
    try:
        model = rm.Session().load(path, model=name)
        result = model.simulate(
            t=(start, stop),
            dt=interval,
            params=params or None,
            config=rm.SimConfig(rtol=1e-10, atol=1e-12),
        )
    except rm.ParseError as e:
        print(f"rumoca cannot parse it: {e}", file=sys.stderr)
        return 1
    except rm.RumocaError as e:
        print(f"rumoca parses it but cannot simulate it: {e}", file=sys.stderr)
        return 3
    names = [n.strip("'") for n in result.names]
    values = result.to_numpy()
    times = np.asarray(result.time)
    count = int(np.floor((stop - start) / interval * (1 + 1e-12)))
    grid = [start + k * interval for k in range(count + 1)]
    if stop - grid[-1] > 1e-12 * max(1.0, abs(stop)):
        grid.append(stop)
    with open(out, "w") as f:
        f.write(",".join(["time"] + columns) + "\n")
        for t in grid:
            # The last sample at this time: after an event that falls on it.
            near = np.nonzero(np.abs(times - t) <= 1e-9 * max(1.0, abs(t)))[0]
            if len(near) == 0:
                print(f"rumoca has no sample at t = {t}", file=sys.stderr)
                return 1
            k = near[-1]
            row = [t] + [values[names.index(c), k] for c in columns]
            f.write(",".join(repr(float(v)) for v in row) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
