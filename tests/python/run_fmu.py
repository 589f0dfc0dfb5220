"""Validates an FMU with FMPy and simulates it with FMPy's own solver (CVODE), writing the
columns given (the states and outputs of `bgl simulate`) as CSV.

    python run_fmu.py MODEL.fmu OUT.csv COLUMNS [NAME=VALUE ...] [--stop T] [--interval H]
                      [--cs]

--cs runs its co-simulation interface (CVODE inside, one step per output interval)
rather than Model Exchange (FMPy's CVODE).

COLUMNS is a comma-separated list. Exits 1 with the problems when validation finds any.
"""
import sys

from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu


def main(argv):
    fmu, out, columns, *rest = argv
    columns = columns.split(",")
    start_values, options = {}, {}
    kind = "ModelExchange"
    it = iter(rest)
    for arg in it:
        if arg == "--cs":
            kind = "CoSimulation"
        elif arg == "--stop":
            options["stop_time"] = float(next(it))
        elif arg == "--interval":
            options["output_interval"] = float(next(it))
        else:
            name, value = arg.split("=", 1)
            start_values[name] = float(value)
    problems = validate_fmu(fmu)
    if problems:
        print("\n".join(problems), file=sys.stderr)
        return 1
    md = read_model_description(fmu)
    experiment = md.defaultExperiment
    options.setdefault("output_interval", float(experiment.stepSize))
    result = simulate_fmu(
        fmu,
        fmi_type=kind,
        relative_tolerance=1e-10,
        start_values=start_values,
        output=columns,
        record_events=False,
        **options,
    )
    with open(out, "w") as f:
        f.write(",".join(["time"] + columns) + "\n")
        for row in result:
            f.write(",".join(repr(float(row[name])) for name in ["time"] + columns) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
