"""``fundamental sweep``: a grid or random design over a problem's parameters, on Dask."""

from __future__ import annotations

import argparse
import textwrap

from ..errors import FundamentalError
from .common import COUNT, SEED, count_type, items, names, number, scheduler


def _sweep_parameters() -> str:
    """The sweep problems' parameters, for ``fundamental sweep --help``."""
    from ..sweeps.problems import PROBLEMS

    lines = ["parameters (default):"]
    for name, prob in PROBLEMS.items():
        lines.append(f"  {name}:")
        for par, spec in prob.parameters.items():
            choices = f"; one of {', '.join(spec.choices)}" if spec.choices else ""
            choices += f"; {spec.span()}" if spec.span() else ""
            lines.append(textwrap.fill(f"{par} ({spec.default}): {spec.meaning}{choices}", 100,
                                       initial_indent="    ", subsequent_indent="      "))
    return "\n".join(lines)


def _number(text: str, what: str) -> float:
    """A flag's text read as a finite number (the API takes numbers, never text to convert);
    ASCII only (float() would read '٣' as 3)."""
    import math

    try:
        x = number(float, text)
    except ValueError:
        raise FundamentalError(f"{what}: expected a number, got {text!r}") from None
    if not math.isfinite(x):
        raise FundamentalError(f"{what}: {text!r} is not a finite number")
    return x


def _value(parameters: dict, name: str, text: str, flag: str):
    """A value of parameter ``name`` from its text: a number, or (a parameter with choices)
    the name itself; an unknown parameter's text is left for the design to refuse by name."""
    par = parameters.get(name)
    return text if par is None or par.choices else _number(text, f"{flag} {name}")


def _axis(text: str, flag: str, parameters: dict):
    """NAME=A:B:N (a range), NAME=V1,V2 (values) or NAME=LO:HI: (name, values), checked, the
    numbers read from the text here."""
    from ..sweeps import linspace

    name, sep, value = text.partition("=")
    if not sep or not name.strip() or not value.strip():
        raise FundamentalError(f"{flag} {text!r}: expected NAME=VALUES")
    name = name.strip()
    if flag == "--random":
        parts = value.split(":")
        if len(parts) != 2:
            raise FundamentalError(f"--random {text!r}: expected NAME=LO:HI")
        return name, tuple(_value(parameters, name, v, flag) for v in parts)
    if flag == "--set":
        return name, _value(parameters, name, value, flag)
    if ":" in value:
        parts = value.split(":")
        if len(parts) != 3:
            raise FundamentalError(f"--grid {text!r}: expected NAME=START:STOP:NUM or NAME=V1,V2,...")
        try:
            num = number(int, parts[2])
        except ValueError:
            raise FundamentalError(f"--grid {name}: the number of values {parts[2]!r} is not an integer") from None
        start, stop = _number(parts[0], f"--grid {name} start"), _number(parts[1], f"--grid {name} stop")
        return name, linspace(f"--grid {name}", start, stop, num)
    return name, tuple(_value(parameters, name, v, flag) for v in items(value, f"--grid {name}"))


def _axes(items: list, flag: str, parameters: dict) -> dict:
    """The axes of one flag, a name given twice refused (a dict would keep the last silently)."""
    out = {}
    for text in items:
        name, value = _axis(text, flag, parameters)
        if name in out:
            raise FundamentalError(f"{flag} {name}: given twice")
        out[name] = value
    return out


def cmd_sweep(args) -> int:
    """``fundamental sweep``: a design on Dask, its table and figure."""
    from ..sweeps import Design, problem, sweep

    parameters = problem(args.problem).parameters
    axes = {flag: _axes(getattr(args, flag[2:]), flag, parameters) for flag in ("--grid", "--random", "--set")}
    design = Design(args.problem, grid=axes["--grid"], random=axes["--random"], samples=args.samples, seed=args.seed,
                    fixed=axes["--set"])
    metrics = names(args.metrics, "--metrics")
    table = sweep(design, args.out, metrics, scheduler=args.scheduler, workers=args.workers, chunk=args.chunk,
                  resume=args.resume, force=args.force, evaluator=args.evaluator, simd=args.simd,
                  max_instances=args.max_instances)
    failed = int((table["status"] != "ok").sum())
    print(table.to_string(max_rows=20))
    print(f"{len(table)} instances, {failed} failed" + (f"; wrote {args.out}/results.parquet, results.csv, figure.png"
                                                        if args.out else ""))
    return 0


def add(sub):
    """Register the sweep subcommand."""
    w = sub.add_parser("sweep", help="a grid or random design over a problem's parameters, on Dask (a local cluster "
                                     "by default), written chunk by chunk as a table",
                       epilog=_sweep_parameters(), formatter_class=argparse.RawDescriptionHelpFormatter)
    w.add_argument("problem", help="allegro-compliance, talos-push or precision-tasks")
    w.add_argument("--grid", action="append", default=[], metavar="NAME=A:B:N|V1,V2,...",
                   help="a grid axis: N values from A to B, or a list of values (repeat the flag for more axes)")
    w.add_argument("--random", action="append", default=[], metavar="NAME=LO:HI",
                   help="a random axis, drawn uniformly --samples times per grid point")
    w.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="a fixed parameter")
    w.add_argument("--samples", type=COUNT, default=1, help="random draws per grid point (default 1)")
    w.add_argument("--seed", type=SEED, default=0)
    w.add_argument("--metrics", help="comma-separated metrics (default: all of the problem's)")
    w.add_argument("--out", metavar="DIR", help="results.parquet, results.csv, figure.png, the chunks (a new folder)")
    w.add_argument("--resume", action="store_true", help="go on with the sweep --out holds (skips its finished chunks)")
    w.add_argument("--force", action="store_true", help="write into a non-empty folder that holds no sweep")
    w.add_argument("--scheduler", default="local", type=scheduler,
                   help="local (a Dask cluster on this machine, default), serial (no Dask), or a scheduler's address")
    w.add_argument("--workers", type=count_type(1, 256), help="processes of the local cluster (default: one per core)")
    w.add_argument("--max-instances", type=count_type(1, 10**9), metavar="N",
                   help="refuse a design of more instances (default 1000000, at most 10^9)")
    w.add_argument("--chunk", type=count_type(1, 10**5),  # sweeps.runner.MAX_CHUNK
                   default=32, help="instances per task (default 32)")
    w.add_argument("--evaluator", metavar="DIR", help="a generated evaluator of the problem's model: its C batch "
                                                      "evaluates each task (allegro-compliance)")
    w.add_argument("--simd", action="store_true", help="run --evaluator's batch across SIMD lanes (built once for this "
                                                       "machine, slower to compile; the same table)")
    w.set_defaults(func=cmd_sweep)
