"""The host's batch entry point across SIMD lanes: the evaluator's flattened (SX) core run on
LANES instances at once, one instance per lane of GCC/Clang vector types, built with the
host's own flags (``-march=native``). Host only: the embedded C the generator writes is not
touched, this source is derived from it when a batch is loaded on the machine that runs it.

Why it is exact: the core is straight-line code of ``+ - * /``, ``sqrt``, squares, ``fabs``, ``fmax``
and ``fmin``; run lane by
lane with the same operations in the same order, contraction into FMA off, every lane rounds
as the scalar core does, so a batch gives the bits ``ev(params)`` gives (a test holds it to
that). The instances are taken (checked and packed) one by one by the evaluator's own host
checks, laid out as structure of arrays (value k of lane l at k * LANES + l), evaluated, and
put back one by one with their status; a last, partial group is padded with its last instance.

A core this transform does not know (kernel calls of the MX shape, any construct other than
the ones above) gives no lane source, and the scalar batch serves.
"""

from __future__ import annotations

import hashlib
import platform
import re
from pathlib import Path

from . import split
from .emit import packed_offsets
from .graph import InputSpec
from .toolchain import build_once, compiler

LANES = 4  # instances per group: one AVX2 register per value (wider vectors are split, and their
#           comparisons and selects scalarized, by the compiler on AVX2: 7x slower, measured)
PART = 500  # statements per part function: gcc compiles the Allegro preload core in 16 s (2000: 60 s)
# the evaluator's own checks and accuracy estimate, copied (those it has: no factorization, no estimator)
HELPERS = ("pivots_ok", "residuals_ok", "turns", "lower", "upper", "cholesky2", "apply", "lu", "norm1", "largest", "inverse_norm1",
           "accuracy", "finite", "take", "take_all")
FLAGS = ["-std=gnu99", "-O2", "-march=native", "-ffp-contract=off", "-fno-math-errno", "-fPIC", "-shared"]

PRELUDE = """#define LANES {LANES}
typedef double lane_t __attribute__((vector_size(8 * LANES)));

#define LANE static inline __attribute__((always_inline))  /* never a call: vectors pass in memory */
typedef long long lane_m __attribute__((vector_size(8 * LANES)));  /* a comparison's lanes: 0 or -1 */

LANE lane_t lane_load(const double *p) {{ lane_t r; memcpy(&r, p, sizeof r); return r; }}
LANE void lane_store(double *p, lane_t x) {{ memcpy(p, &x, sizeof x); }}
LANE lane_t lane_splat(double x) {{ lane_t r; int l; for (l = 0; l < LANES; ++l) r[l] = x; return r; }}
LANE lane_t lane_sqrt(lane_t x) {{ lane_t r; int l; for (l = 0; l < LANES; ++l) r[l] = sqrt(x[l]); return r; }}
LANE lane_t lane_fabs(lane_t x) {{ lane_t r; int l; for (l = 0; l < LANES; ++l) r[l] = fabs(x[l]); return r; }}
LANE lane_t lane_fmax(lane_t x, lane_t y) {{ lane_t r; int l; for (l = 0; l < LANES; ++l) r[l] = fmax(x[l], y[l]); return r; }}
LANE lane_t lane_fmin(lane_t x, lane_t y) {{ lane_t r; int l; for (l = 0; l < LANES; ++l) r[l] = fmin(x[l], y[l]); return r; }}
/* C's 0/1 of a comparison, and its c ? x : y (c true where not zero, NaN included) */
LANE lane_t lane_bool(lane_m m) {{ return (lane_t)((lane_m)lane_splat(1.) & m); }}
LANE lane_t lane_select(lane_t c, lane_t x, lane_t y) {{
  lane_m m = (lane_m)(c != lane_splat(0.));
  return (lane_t)(((lane_m)x & m) | ((lane_m)y & ~m));
}}

"""  # the lane type and its operations (C): the C semantics of the scalar core's statements

_DECLARE = re.compile(r"casadi_real ((?:a\d+, )*a\d+);")
_LOAD = re.compile(r"(a\d+)=arg\[(\d+)\]\? arg\[\2\]\[(\d+)\] : 0;")
_STORE = re.compile(r"if \(res\[(\d+)\]!=0\) res\[\1\]\[(\d+)\]=(a\d+);")
_X = r"(a\d+|-?\d+\.?\d*(?:e[-+]?\d+)?)"  # an operand: a variable or a literal
_FORMS = [  # CasADi's SX statements (right-hand sides) and their lane forms
    (re.compile(rf"\({_X}([-+*/]){_X}\)"), lambda x, op, y: f"{x}{op}{y}"),
    (re.compile(rf"\({_X}(<=|<|==|!=){_X}\)"), lambda x, op, y: f"lane_bool({x}{op}{y})"),
    (re.compile(rf"\({_X}(&&|\|\|){_X}\)"),
     lambda x, op, y: f"lane_bool(({x}!=lane_splat(0.)){op[0]}({y}!=lane_splat(0.)))"),
    (re.compile(rf"\(-{_X}\)"), lambda x: f"-{x}"),
    (re.compile(rf"\(!{_X}\)"), lambda x: f"lane_bool({x}==lane_splat(0.))"),
    (re.compile(rf"\({_X}\?{_X}:{_X}\)"), lambda c, x, y: f"lane_select({c}, {x}, {y})"),
    (re.compile(rf"casadi_sq\({_X}\)"), lambda x: f"{x}*{x}"),
    (re.compile(rf"sqrt\({_X}\)"), lambda x: f"lane_sqrt({x})"),
    (re.compile(rf"(?:casadi_)?fabs\({_X}\)"), lambda x: f"lane_fabs({x})"),
    (re.compile(rf"casadi_fmax\({_X},{_X}\)"), lambda x, y: f"lane_fmax({x}, {y})"),
    (re.compile(rf"casadi_fmin\({_X},{_X}\)"), lambda x, y: f"lane_fmin({x}, {y})"),
    (re.compile(_X), lambda x: x),
]


def _lane_statement(line: str) -> str | None:
    """One statement of the scalar core as the lane core's, or None if it is not known."""
    if d := _DECLARE.fullmatch(line):
        return f"lane_t {d.group(1)};"
    if d := _LOAD.fullmatch(line):
        return f"{d.group(1)}=lane_load(arg[{d.group(2)}] + {d.group(3)} * LANES);"
    if d := _STORE.fullmatch(line):
        return f"lane_store(res[{d.group(1)}] + {d.group(2)} * LANES, {d.group(3)});"
    target, _, rhs = line.rstrip(";").partition("=")
    if not re.fullmatch(r"a\d+", target) or not line.endswith(";"):
        return None
    for form, lane in _FORMS:
        if d := form.fullmatch(rhs):
            # every literal as a vector of it: the operations are then vector-vector, and exact
            args = [g if g in {"+", "-", "*", "/", "<", "<=", "==", "!=", "&&", "||"} or g.startswith("a")
                    else f"lane_splat({g})" for g in d.groups()]
            return f"{target}={lane(*args)};"
    return None


def lane_core(source: str, top: int) -> str | None:
    """The core function ``casadi_f<top>`` of an evaluator's C over vectors of LANES values, as
    ``lane_core(arg, res, v)`` calling parts of at most PART statements; None unless the core is
    straight-line SX code of the known statements.

    Why parts: one function of 40,000 vector statements takes a compiler minutes (register
    allocation over all of them); parts of a few thousand take it seconds, and a value that lives
    from one part into a later one goes through ``v`` (liveness on the straight-line code)."""
    if len(re.findall(r"^static int casadi_f\d+\(", source, flags=re.M)) != 1:
        return None  # the MX shape: kernel calls with work arrays
    body = split.statements(source, top)  # the core's statements, its parts (codegen.split) joined
    if body is None:
        return None
    statements = []
    for line in body:
        if line.startswith(("(void)", "casadi_real ")) or line == "return 0;":
            continue  # the scalar signature's unused parameters, declarations (made per part), the end
        statement = _lane_statement(line)
        if statement is None:
            return None
        statements.append(statement)
    parts = [statements[k:k + PART] for k in range(0, len(statements), PART)]
    return "\n".join(_parts(parts))


def _parts(parts: list) -> list:
    """The C of the part functions and of lane_core calling them in order."""
    def uses_defs(part):
        used, defined = [], []
        for st in part:
            target, _, rhs = st.partition("=") if st.startswith("a") else ("", "", st)
            for v in re.findall(r"\ba(\d+)\b", rhs):
                if v not in defined and v not in used:
                    used.append(v)
            if target.startswith("a"):
                defined.append(target[1:])
        return used, defined
    info = [uses_defs(p) for p in parts]
    live_after, later = [], set()
    for used, defined in reversed(info):
        live_after.append(set(later))
        later = (later - set(defined)) | set(used)
    live_after.reverse()
    slots = {v: k for k, v in enumerate(sorted({v for u, d in info for v in u + d}, key=int))}
    out = []
    for k, (part, (used, defined), after) in enumerate(zip(parts, info, live_after, strict=True)):
        names = sorted(set(used) | set(defined), key=int)
        out.append(f"static void lane_part{k}(const double **arg, double **res, double *v) {{")
        out.append("  lane_t " + ", ".join(f"a{n}" for n in names) + ";" if names else "")
        out.append("  (void)arg; (void)res; (void)v;")
        out += [f"  memcpy(&a{n}, v + {slots[n]} * LANES, sizeof(lane_t));" for n in used]
        out += ["  " + st for st in part]
        out += [f"  memcpy(v + {slots[n]} * LANES, &a{n}, sizeof(lane_t));"
                for n in dict.fromkeys(defined) if n in after]
        out.append("}\n")
    out.append(f"enum {{ LANE_SLOTS = {max(len(slots), 1)} }};  /* values passed between parts */\n")
    out.append("static void lane_core(const double **arg, double **res, double *v) {")
    out += [f"  lane_part{k}(arg, res, v);" for k in range(len(parts))]
    out.append("}")
    return out


def lane_source(out: Path, meta: dict) -> str | None:
    """The translation unit of the lane batch for the evaluator in ``out`` (None: no lane core)."""
    name = meta["name"]
    source = (out / f"{name}.c").read_text()
    top = re.search(r"if \(casadi_f(\d+)\(arg, res,", source)
    residuals = re.search(r"pivots\[\d+\],residuals\[(\d+)\],conditioning\[(\d+)\]\)", source)
    body = lane_core(source, int(top.group(1))) if top and residuals else None
    if body is None:
        return None
    prelude = PRELUDE.format(LANES=LANES)
    helpers = "\n".join(filter(None, (_function(source, f) for f in _helpers(source, name))))
    upper, outputs = name.upper(), meta["outputs"]
    n_in, n_out, n_piv, n_res = len(meta["inputs"]), len(outputs), meta["n_pivots"], int(residuals.group(1))
    n_cond, n_factors = int(residuals.group(2)), len(meta["factors"])
    sizes = [o["rows"] * o["cols"] for o in outputs]
    offsets = [sum(sizes[:k]) for k in range(n_out + 1)]
    in_starts = packed_offsets([InputSpec(i["name"], i["rows"], i["cols"], i["structure"], "") for i in meta["inputs"]])
    return f"""/* Derived from {name}.c by fundamental's codegen.lanes for this host; not portable. */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "{name}.h"

{helpers}

{prelude}
{body}

static const long out_size[{n_out}] = {{ {", ".join(map(str, sizes))} }};
static const long out_offset[{n_out + 1}] = {{ {", ".join(map(str, offsets))} }};
static const long in_offset[{n_in + 1}] = {{ {", ".join(map(str, in_starts))} }};

/* One instance per lane: take, transpose, evaluate, check, estimate and put back, group by group.
   work: {upper}_RAW_WORK_SIZE doubles (the takes' and the estimate's scratch). Returns the count of
   instances not OK, or -1 if the group buffers could not be allocated. */
long {name}_eval_batch_lanes(long first, long count, const double *const *raw, double *const *out,
                             double *work, int *status, double *accuracy) {{
  enum {{ PK = {upper}_PACKED_SIZE, NO = {offsets[-1]}, NP = {n_piv}, NR = {n_res}, NC = {n_cond}, NV = NO + NP + NR + NC }};
  double *soa_in = malloc(sizeof(double) * LANES * (PK + NV + LANE_SLOTS));
  double *soa_out = soa_in + LANES * PK, *slots = soa_out + LANES * NV, *packed = work + {upper}_WORK_SIZE, *scratch = packed + PK;
  double *kappa = work + 1, *estimate_scratch = kappa + {n_factors}, *lane_vals = malloc(sizeof(double) * (NV + 1)), estimate;
  const double *arg[{n_in}], *raw_n[{n_in}];
  double *res[{n_out + 3}];
  long g, n, end = first + count, failed = 0;
  int rc[LANES], i, l, k;
  if (!soa_in || !lane_vals) {{
    free(soa_in);
    free(lane_vals);
    return -1;
  }}
  for (i = 0; i < {n_in}; ++i) arg[i] = soa_in + LANES * in_offset[i];
  for (i = 0; i < {n_out}; ++i) res[i] = soa_out + LANES * out_offset[i];
  res[{n_out}] = soa_out + LANES * NO;
  res[{n_out + 1}] = soa_out + LANES * (NO + NP);
  res[{n_out + 2}] = soa_out + LANES * (NO + NP + NR);
  for (g = first; g < end; g += LANES) {{
    for (l = 0; l < LANES; ++l) {{
      n = g + l < end ? g + l : end - 1;
{_indent(_takes(meta), 6)}
      rc[l] = {name}_take_all(raw_n, packed, scratch, 0);
      if (rc[l]) memset(packed, 0, sizeof(double) * PK);  /* a refused lane computes harmless zeros */
      for (k = 0; k < PK; ++k) soa_in[k * LANES + l] = packed[k];
    }}
    lane_core(arg, res, slots);
    for (l = 0; l < LANES && g + l < end; ++l) {{
      n = g + l;
      for (k = 0; k < NV; ++k) lane_vals[k] = soa_out[k * LANES + l];
      estimate = NAN;
      if (!rc[l]) {{
        if (!{name}_pivots_ok(lane_vals + NO) || !{name}_residuals_ok(lane_vals + NO + NP)) {{
          rc[l] = {upper}_ERR_SINGULAR;
          estimate = INFINITY;
        }} else {{
          estimate = {name}_accuracy(lane_vals + NO + NP + NR, kappa, estimate_scratch);
          if (!{name}_finite(lane_vals, NO))
            rc[l] = {upper}_ERR_NONFINITE;
          else if (!(estimate <= {upper}_ACCURACY_RTOL))
            rc[l] = {upper}_INACCURATE;
        }}
        for (i = 0; i < {n_out}; ++i)  /* written whatever the status, as the scalar batch does */
          memcpy(out[i] + n * out_size[i], lane_vals + out_offset[i], sizeof(double) * out_size[i]);
      }}
      if (status) status[n] = rc[l];
      if (accuracy) accuracy[n] = estimate;
      if (rc[l]) ++failed;
    }}
  }}
  free(soa_in);
  free(lane_vals);
  return failed;
}}
"""


def _helpers(source: str, name: str) -> list:
    """The names of the helpers to copy, in their order: HELPERS, with the estimates written out
    for small factorizations (NAME_inverse_norm1_K, codegen.estimate) before the accuracy that calls them."""
    written_out = re.findall(rf"^static double ({name}_inverse_norm1_\d+)\(", source, flags=re.M)
    names = [f"{name}_{f}" for f in HELPERS]
    at = names.index(f"{name}_accuracy")
    return names[:at] + written_out + names[at:]


def _function(source: str, name: str) -> str:
    """The text of the static function ``name`` in ``source`` (its line to its closing brace),
    or "" if there is none."""
    found = re.search(rf"^static \w+ {name}\(", source, flags=re.M)
    if not found:
        return ""
    start = found.start()
    depth, i = 0, source.index("{", start)
    while True:
        depth += {"{": 1, "}": -1}.get(source[i], 0)
        i += 1
        if depth == 0:
            return source[start:i] + "\n"


def _takes(meta) -> str:
    return "\n".join(f"raw_n[{k}] = raw[{k}] + n * {i['rows'] * i['cols']};" for k, i in enumerate(meta["inputs"]))


def _indent(text: str, n: int) -> str:
    return "\n".join(" " * n + line for line in text.splitlines())


def host_identity() -> bytes:
    """What a -march=native build depends on: the machine and its CPU's features (a folder
    shared by machines of other CPUs gets a library of their own, never an illegal instruction)."""
    try:
        flags = next((line for line in Path("/proc/cpuinfo").read_text().splitlines()
                      if line.startswith(("flags", "Features"))), "")
    except OSError:
        flags = ""
    return f"{platform.machine()} {platform.processor()} {flags}".encode()


def compile_lanes(out: Path, meta: dict):
    """The lane batch's library for the evaluator in ``out``, built once per source and host;
    None where there is no lane core or the compiler cannot build it (the scalar batch serves)."""
    source = lane_source(out, meta)
    if source is None:
        return None
    cmd = [compiler(), *FLAGS]
    digest = hashlib.sha256(source.encode() + (out / f"{meta['name']}.c").read_bytes() + " ".join(cmd).encode()
                            + host_identity()).hexdigest()[:12]
    lib = out / f"_lanes-{digest}.so"
    if build_once(lib, lambda tmp: [*cmd, f"-I{out}", "-x", "c", "-o", tmp, "-", "-lm"], source):
        return None
    return lib
