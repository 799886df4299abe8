"""What the experiment scripts that play `peg run` one seed at a time share:
the `peg` binary they run, their command line (PRESET [N] [FROM] [--first])
and the scenario arguments for a preset, or for the first specification's
agent laid over it (decision.route "straight", avoid "none", separation
"share")."""
import os, sys

HERE = os.path.dirname(os.path.abspath(__file__))
PEG = os.environ.get("PEG", os.path.join(HERE, "..", "target", "release", "peg"))


def command_line(preset, n, start):
    """(preset, n, start, first_spec) from sys.argv, with these defaults."""
    args = [a for a in sys.argv[1:] if a != "--first"]
    first_spec = "--first" in sys.argv[1:]
    preset = args[0] if len(args) > 0 else preset
    n = int(args[1]) if len(args) > 1 else n
    start = int(args[2]) if len(args) > 2 else start
    return preset, n, start, first_spec


def scenario_args(preset, first_spec, tmp):
    """`peg run` arguments naming the scenario: the preset, or a file in
    `tmp` that lays the first specification's decision keys over it."""
    if not first_spec:
        return ["--preset", preset]
    path = os.path.join(tmp, "first.toml")
    with open(path, "w") as f:
        f.write(f'base = "{preset}"\n[decision]\nroute = "straight"\navoid = "none"\nseparation = "share"\n')
    return [path]
