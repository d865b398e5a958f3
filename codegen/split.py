"""Flattened (SX) core functions split into part functions, so that no function of the
generated C is large.

CasADi writes an SX function as one C function of straight-line statements over locals
``a0..a<n-1>`` (``casadi_real a0, a1, ...;``): for the TALOS posture evaluator with its force
stage, 571,000 statements, 13.5 MB of C. One function that large is past what Thumb-2 branches
reach: ``arm-none-eabi-gcc -mcpu=cortex-m7`` refuses it ("conditional branch out of range", a
conditional branch reaches 1 MB; so it did the Allegro posture core's, 114,000 statements), and
a compiler's register allocation over it is slow. Here
each such function becomes a dispatcher calling part functions of at most ``PART`` statements
in order. The statements are CasADi's, unchanged and in their order, so the results are the
same to the bit: a value that lives from one part into a later one is stored in the function's
work vector ``w`` at its local's index (``a17`` in ``w[17]``: CasADi sizes ``w`` of an SX
function, ``sz_w``, to its locals and leaves it unused) after its last write in its part, and
read back before its first use in a later part (liveness on the straight-line code). The work
buffer does not grow.

A function holding anything other than those statements (a call, a loop, a use of ``w``) is
left as it is, as is one of at most ``PART`` statements. ``statements`` gives back a function's
statements, parts joined, for the SIMD lanes (``codegen.lanes``).
"""

from __future__ import annotations

import re

# Statements per part function. The Allegro posture core (114,000 statements, 57 parts) is, for a
# Cortex-M7 at -O1, 1.01 MB of text, its largest part 30 kB (far inside Thumb-2's 1 MB conditional
# branch range), a call's stack 5.5 kB; on the host it runs as fast as the unsplit function (45 us
# a call) and compiles faster (15 against 21 s at -O1). Parts of 500 statements: 1.05 MB, 19 s; of
# 8000: 1.03 MB, frames of 7 kB, 28 s. (With every load at a part's start and every store at its
# end: 1.39 MB, 10 kB of stack, a quarter slower.) The TALOS posture core with its force stage
# (571,000 statements, 289 parts): 4.8 MB of text, largest part 40 kB, stack 5 kB, host compile
# 106 s (unsplit: 299 s, and it does not assemble for Thumb-2).
PART = 2000

HEAD = re.compile(r"^static int casadi_f(\d+)\(const casadi_real\*\* arg, casadi_real\*\* res, casadi_int\* iw, "
                  r"casadi_real\* w, int mem\) \{\n", flags=re.M)
VOID = "(void)arg; (void)res; (void)iw; (void)w; (void)mem;"
DECLARE = re.compile(r"casadi_real (a\d+(?:, a\d+)*);")
ASSIGN = re.compile(r"(a\d+)=([^;{}]*);")
STORE = re.compile(r"if \(res\[\d+\]!=0\) res\[\d+\]\[\d+\]=([^;{}]*);")
FORBIDDEN = re.compile(r"\b(?:w|iw|mem|casadi_f\d+)\b")  # a statement using the work vector or calling
LOCAL = re.compile(r"\ba(\d+)\b")
SLOT = re.compile(r"(?:a\d+=w\[\d+\]|w\[\d+\]=a\d+);")  # a part's loads and stores of live values
PER_LINE = 12  # names per declaration line, as CasADi writes them


def split_core(src: str, prefix: str) -> str:
    """``src`` (a tidied core, codegen.emit.core_source) with every flattened function of more
    than PART statements split into parts named ``<prefix>f<index>_part<k>``."""
    out, at = [], 0
    for head in HEAD.finditer(src):
        end = src.index("\n}\n", head.end()) + 3
        body = _body(src[head.end():end - 3])
        if body is None or len(body[1]) <= PART:
            continue
        out += [src[at:head.start()], _split(head.group(0), int(head.group(1)), *body, prefix)]
        at = end
    return "".join(out) + src[at:]


def _body(text: str):
    """(declared locals, statements) of a flattened function's body, or None if it holds
    anything else."""
    lines = [line.strip() for line in text.split("\n")]
    if not lines or lines[0] != VOID or lines[-1] != "return 0;":
        return None
    declared, statements = set(), []
    for line in lines[1:-1]:
        if d := DECLARE.fullmatch(line):
            if statements:
                return None  # a declaration after a statement: not CasADi's straight-line form
            declared.update(v.strip() for v in d.group(1).split(","))
        elif (ASSIGN.fullmatch(line) or STORE.fullmatch(line)) and not FORBIDDEN.search(line.replace("arg[", "")):
            statements.append(line)
        else:
            return None
    if not all(f"a{v}" in declared for line in statements for v in LOCAL.findall(line)):
        return None
    return declared, statements


def _defs_uses(part: list) -> tuple[list, list, set]:
    """The locals a part reads before it writes them (in order of first use), the ones it
    writes (in order), and the ones it reads at all."""
    read_first, written, read = [], [], set()
    seen = set()
    for line in part:
        target = ASSIGN.fullmatch(line)
        rhs = target.group(2) if target else STORE.fullmatch(line).group(1)
        for v in LOCAL.findall(rhs):
            read.add(v)
            if v not in seen:
                seen.add(v)
                read_first.append(v)
        if target:
            v = target.group(1)[1:]
            seen.add(v)
            written.append(v)
    return read_first, list(dict.fromkeys(written)), read


def _split(head: str, index: int, declared: set, statements: list, prefix: str) -> str:
    parts = [statements[k:k + PART] for k in range(0, len(statements), PART)]
    info = [_defs_uses(p) for p in parts]
    live_after, later = [], set()  # the locals each part's successors read before writing them
    for read_first, written, _ in reversed(info):
        live_after.append(set(later))
        later = (later - set(written)) | set(read_first)
    live_after.reverse()
    name = f"{prefix}f{index}_part"
    out = []
    for k, (part, (read_first, written, read), after) in enumerate(zip(parts, info, live_after, strict=True)):
        used = sorted(set(read_first) | set(written), key=int)
        out.append(f"static void {name}{k}(const casadi_real** arg, casadi_real** res, casadi_real* w) {{")
        out.append("  (void)arg; (void)res; (void)w;")
        out += [f"  casadi_real {', '.join(f'a{v}' for v in used[i:i + PER_LINE])};"
                for i in range(0, len(used), PER_LINE)]
        # stored: what a later part reads, and what nothing reads (no set-but-unused local)
        out += _placed(part, read_first, [v for v in written if v in after or v not in read])
        out.append("}\n")
    out.append(f"/* {len(statements)} statements in {len(parts)} parts of at most {PART} (codegen.split): a value "
               f"one part passes to a later one is kept in w at its local's index */")
    out.append(head.rstrip("\n"))
    out.append(f"  {VOID}")
    out += [f"  {name}{k}(arg, res, w);" for k in range(len(parts))]
    out.append("  return 0;")
    out.append("}\n")
    return "\n".join(out)


def _placed(part: list, loads: list, stores: list) -> list:
    """The part's statements with each load just before the first statement reading the value and
    each store just after the last one writing it: a value is live in a register over its uses
    only (loaded all at the start and stored all at the end, the Allegro core spent a quarter more
    time, its values spilled to the stack between the loads and their uses)."""
    first_read, last_write = {}, {}
    for k, line in enumerate(part):
        target = ASSIGN.fullmatch(line)
        for v in LOCAL.findall(target.group(2) if target else STORE.fullmatch(line).group(1)):
            first_read.setdefault(v, k)
        if target:
            last_write[target.group(1)[1:]] = k
    before, after = {}, {}
    for v in loads:
        before.setdefault(first_read[v], []).append(f"  a{v}=w[{int(v)}];")
    for v in stores:
        after.setdefault(last_write[v], []).append(f"  w[{int(v)}]=a{v};")
    out = []
    for k, line in enumerate(part):
        out += before.get(k, []) + [f"  {line}"] + after.get(k, [])
    return out


def statements(src: str, index: int) -> list | None:
    """The statements of the flattened function ``casadi_f<index>`` in ``src``, its parts
    joined and their loads and stores of live values left out (the function as CasADi wrote
    it, declarations aside); None if there is no such function."""
    head = re.search(rf"^static int casadi_f{index}\(.*?\{{\n(.*?)^\}}\n", src, flags=re.M | re.S)
    if not head:
        return None
    lines = [line.strip() for line in head.group(1).splitlines()]
    calls = [line for line in lines if re.fullmatch(rf"\w+_f{index}_part\d+\(arg, res, w\);", line)]
    if not calls:
        return lines
    bodies = {m.group(1): m.group(2) for m in re.finditer(rf"^static void (\w+_f{index}_part\d+)\(.*?\{{\n(.*?)^\}}\n",
                                                          src, flags=re.M | re.S)}
    joined = []
    for call in calls:
        joined += [line.strip() for line in bodies[call.split("(")[0]].splitlines()
                   if not SLOT.fullmatch(line.strip()) and not line.strip().startswith(("(void)", "casadi_real "))]
    return joined
