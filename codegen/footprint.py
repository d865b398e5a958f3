"""The memory a generated folder's C needs, in bytes, as far as it is known at generation: the
caller-owned buffers (inputs, outputs, the work buffers of the entry points), the force stage's
state, and the heap DAQP's setup allocates once (a force stage over pyramids; the interior point
of the exact cones keeps every buffer in its state). The folder's README states them
(templates/README.md.j2). What depends on the compiler and the target (code size, stack frames,
the padding of DAQP's structs) is measured by ``make size`` there, with the cross-compiler
(templates/Makefile.j2, stack.awk.j2), not guessed here.
"""

from __future__ import annotations

import re

DOUBLE, INT = 8, 4  # bytes, on the host and on a 32-bit microcontroller alike (AAPCS: double is 8)
TYPES = {"double": DOUBLE, "int": INT, "c_float": DOUBLE}


def evaluator(spec, work_size: int, raw_work_size: int) -> list:
    """(what, bytes, how it is known) rows of the evaluator's buffers."""
    inputs = sum(i.nnz for i in spec.inputs)
    outputs = sum(o.rows * o.cols for o in spec.outputs)
    name = spec.name.upper()
    return [(f"work buffer of `{spec.name}_eval` (`{name}_WORK_SIZE` = {work_size} doubles)", DOUBLE * work_size),
            (f"inputs, packed ({inputs} doubles: the `{name}_*_SIZE` of the inputs)", DOUBLE * inputs),
            (f"outputs ({outputs} doubles)", DOUBLE * outputs),
            (f"host entry points only: work of `{spec.name}_eval_raw` (`{name}_RAW_WORK_SIZE` = {raw_work_size} "
             f"doubles, in place of the work buffer above)", DOUBLE * raw_work_size)]


def state_arrays(header: str, name: str) -> int:
    """The bytes of ``<name>_forces_state``'s own fields (its arrays, counters and scale) in the
    rendered ``<name>_forces.h``, DAQP's two structs (``DAQPWorkspace``, ``DAQPProblem``: pointers
    and counters, whose size and padding depend on the target) left out."""
    body = re.search(rf"typedef struct \{{\n(.*?)\}} {name}_forces_state;", header, flags=re.S).group(1)
    body = re.sub(r"/\*.*?\*/", "", body, flags=re.S)
    total = 0
    for declaration in filter(None, (d.strip() for d in body.split(";"))):
        kind, _, declarators = declaration.partition(" ")
        if kind.startswith("DAQP"):
            continue
        for d in declarators.split(","):
            dims = re.findall(r"\[([\d\s*]+)\]", d)
            count = 1
            for dim in dims:
                for factor in dim.split("*"):
                    count *= int(factor)
            total += TYPES[kind] * count
    return total


def daqp_settings(types_header: str) -> int:
    """sizeof(DAQPSettings) (its doubles and ints, each aligned to its size), from daqp_types.h."""
    text = re.sub(r"//[^\n]*|/\*.*?\*/", "", types_header, flags=re.S)
    body = re.search(r"typedef struct\s*\{([^{}]*)\}\s*DAQPSettings;", text).group(1)
    offset, align = 0, 1
    for declaration in filter(None, (d.strip() for d in body.split(";"))):
        kind, _, declarators = declaration.partition(" ")
        size = TYPES[kind]
        for _ in declarators.split(","):
            offset = -(-offset // size) * size + size
            align = max(align, size)
    return -(-offset // align) * align


def daqp_heap(n: int, m: int, settings: int) -> int:
    """The bytes DAQP 0.11.0's ``setup_daqp`` allocates for a quadratic program of n variables and
    m general constraints (no simple bounds, no soft, binary or equality constraints, H and f
    given), as the force stage's init calls it: the settings, the working set's iterates and
    factors (``allocate_daqp_workspace``) and the problem's data (``allocate_daqp_ldp``). A call
    allocates nothing more (checked under valgrind: tests/c_codegen/test_mcu.py)."""
    workspace = (5 * (n + 1) + (n + 1) * (n + 2) // 2 + 2 * n) * DOUBLE + (n + 1 + n) * INT
    ldp = (4 * m + n * m + n * (n + 1) // 2 + n) * DOUBLE + m * INT
    return settings + workspace + ldp


def forces(header: str, types_header: str | None, n_f: int, m: int, name: str) -> list:
    """(what, bytes) rows of the force stage: its state's own fields and, with DAQP (its
    ``daqp_types.h`` given), DAQP's heap; the interior point keeps everything in the state."""
    if types_header is None:
        return [(f"`{name}_forces_state`: every buffer of the force stage (its fields; `make size` prints the "
                 f"`sizeof` on the target, padding included)", state_arrays(header, name))]
    return [(f"`{name}_forces_state`: its own fields (plus DAQP's `DAQPWorkspace` and `DAQPProblem`, a few hundred "
             f"bytes of pointers and counters: `make size` prints the whole `sizeof` on the target)",
             state_arrays(header, name)),
            (f"heap DAQP allocates once, in `{name}_forces_init` (malloc; freed by `{name}_forces_free`): "
             f"its settings, working set and problem data for {n_f} variables and {m} constraints",
             daqp_heap(n_f, m, daqp_settings(types_header)))]
