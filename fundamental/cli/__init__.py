"""The ``fundamental`` command.

    fundamental derive grasp [--levels L] [--no-preload] [--inputs a,b] [--latex F] [--markdown F]
                             [--notation F] [--trace] [--check N]
    fundamental compare grasp [--levels L] [--no-preload] --random N --seed S [--sizes n_c=9,...]
                              [--backend c]
    fundamental codegen grasp [--levels L] [--no-preload] --sizes n_c=12,n_q=16,n_s=2 --out DIR
                              [--structure K_c=diagonal,...] [--outputs named|all|f:sigma_r,...]
                              [--name NAME] [--shape sx|mx|auto] [--force]
    fundamental codegen grasp --robot allegro_right_hand [--contacts link_3.0_tip,...] [--blocks G,J] --out DIR
    fundamental codegen grasp --example precision-grasp --out DIR
    fundamental codegen humanoid --robot talos [--contacts feet,hands] --out DIR

    fundamental humanoid push|slope|controllability [--robot talos] [--mu 0.1,0.5] [--cone exact|inner|outer]
                                                    [--facets K] [--out DIR]
    fundamental humanoid stance|forces [--contacts feet,hands,knees,torso] [--posture NAME]
                                       [--objective margin|min_norm|barrier] [--cone ...]

    fundamental manifold EXAMPLE equilibrium|path|regulation|plan [--synergies] [--vsa] [--load object|world]
                         [--set NAME=v1,v2,...] [--friction MU] [--scale S --entries i,j;k,l | --eigenvalues ...]
                         [--rotate A --move x,y --seed S --time T] [--out DIR]

    fundamental grasp-plan HAND OBJECT [--size a,b,c] [--pose x,y,z[,rx,ry,rz]] [--samples N] [--seed S]
                           [--index epsilon|isotropy|...] [--mu MU] [--synergies K] [--compare-human] [--out DIR]

Exit codes: 0 success, 1 a comparison above its tolerance, 2 bad input.
"""

from __future__ import annotations

import sys
import warnings

from ..errors import FundamentalError
from ..version import __version__
from . import derive, examples, generate, grasp_plan, humanoid, manifold, quality, sweep
from .common import Parser, check_every_flag, tell

COMMANDS = (derive, generate, examples, humanoid, quality, grasp_plan, manifold, sweep)  # in the order of --help


def parser() -> Parser:
    """The argument parser of the ``fundamental`` command: one subcommand module after another."""
    top = Parser(prog="fundamental", description=__doc__.split("\n")[0])
    top.add_argument("--version", action="version", version=f"fundamental {__version__}")
    sub = top.add_subparsers(dest="command", required=True, parser_class=Parser)
    for command in COMMANDS:
        command.add(sub)
    for p in sub.choices.values():
        check_every_flag(p)
    return top


def _one_line(e: BaseException) -> str:
    return " ".join(str(e).split()) or type(e).__name__


def _tell(said: list):
    """The warnings a command raised, one line each on stderr (``warning: Category: message``),
    each message once: Python's own format adds the file, line and source text of the caller."""
    seen = set()
    for w in said:
        line = f"warning: {w.category.__name__}: {_one_line(w.message)}"
        if line not in seen:
            seen.add(line)
            tell(line)


def main(argv=None) -> int:
    """Run the command line; returns the exit code: 0 success, 1 a comparison above its
    tolerance, 2 bad input (one line on stderr, no traceback), 130 interrupted."""
    try:
        args = parser().parse_args(argv)
    except SystemExit as e:  # a bad argument (exit 2, one line), --help or --version (exit 0)
        return e.code
    try:
        with warnings.catch_warnings(record=True) as said:  # told after the command, one line each
            code = args.func(args)
        _tell(said)
        return code
    except FundamentalError as e:  # the refusal alone: what led to it is in the one line
        tell(f"error: {_one_line(e)}")
        return 2
    except OSError as e:  # a file system refusal the checks could not foresee (a full disk, a read-only mount)
        tell(f"error: {_one_line(e)}")
        return 2
    except MemoryError:
        tell("error: out of memory; choose smaller sizes or fewer instances")
        return 2
    except KeyboardInterrupt:
        tell("error: interrupted; files are written whole or not at all")
        return 130


if __name__ == "__main__":
    sys.exit(main())
