"""A folder an embedded engineer wires up: ``make size`` cross-compiles it for a Cortex-M7
(strict warnings) and prints the code size, the largest stack frames and the stack of a call;
the README states the buffers known at generation; the test programs run clean under valgrind,
and DAQP's heap is what the README says (codegen.footprint)."""

import re
import shutil
import subprocess

import pytest
from oracles import host_sizeof

from codegen import footprint
from fundamental.cli import main

CROSS = shutil.which("arm-none-eabi-gcc")
VALGRIND = shutil.which("valgrind")
no_cross = pytest.mark.skipif(CROSS is None, reason="arm-none-eabi-gcc is not installed (Debian: gcc-arm-none-eabi; "
                                                    ".ci/run installs it)")
no_valgrind = pytest.mark.skipif(VALGRIND is None, reason="valgrind is not installed (.ci/run installs it)")


def codegen(*argv):
    assert main(["codegen", *argv]) == 0


@pytest.fixture(scope="module")
def precision(tmp_path_factory):
    out = tmp_path_factory.mktemp("mcu") / "pg"
    codegen("grasp", "--example", "precision-grasp", "--blocks", "G,J,Q,U", "--name", "pg", "--structure",
            "K_c=diagonal,K_q=diagonal", "--out", str(out))
    return out


def make_size(out) -> dict:
    """`make size` run in ``out``: its text, data and bss totals, the largest frame and each
    stack line (root -> bytes)."""
    done = subprocess.run(["make", "-s", "size"], cwd=out, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]  # -Werror for the Cortex-M7 too
    text, data, bss = (int(v) for v in re.search(r"^\s*(\d+)\s+(\d+)\s+(\d+)\s+\d+\s+\w+\s+\(TOTALS\)$", done.stdout,
                                                 flags=re.M).groups())
    frames = re.findall(r"^\S+:\d+:\d+:(\w+)\t(\d+)\t(\w+)$", done.stdout, flags=re.M)
    stacks = {root: int(n) for root, n in re.findall(r"^  (\w+): (\d+) bytes", done.stdout, flags=re.M)}
    return dict(text=text, data=data, bss=bss, frames=frames, stacks=stacks, stdout=done.stdout)


def readme_bytes(out, what: str) -> int:
    row = next(line for line in (out / "README.md").read_text().splitlines() if line.startswith(f"| {what}"))
    return int(row.rsplit("|", 2)[1].replace(",", ""))


def test_the_readme_states_the_work_buffer_bytes(precision):
    header = (precision / "pg.h").read_text()
    work = int(re.search(r"^#define PG_WORK_SIZE (\d+)", header, flags=re.M).group(1))
    raw = int(re.search(r"^#define PG_RAW_WORK_SIZE (\d+)", header, flags=re.M).group(1))
    assert readme_bytes(precision, "work buffer of `pg_eval`") == 8 * work
    assert readme_bytes(precision, "host entry points only") == 8 * raw
    assert "`make size`" in (precision / "README.md").read_text()


@no_cross
def test_make_size_cross_compiles_and_prints_code_and_stack(precision):
    size = make_size(precision)
    assert size["text"] > 10_000 and size["data"] == 0 and size["bss"] == 0  # no static data, mutable or not
    assert size["frames"] and all(kind == "static" for _, _, kind in size["frames"])  # no dynamic frame
    largest = max(int(n) for _, n, _ in size["frames"])
    assert largest <= size["stacks"]["pg_eval"] < 64 * 1024
    assert "pg_eval > pg_f0_part0" in size["stdout"]  # the chain is named
    # the split keeps every function small (Thumb-2's conditional branches reach 1 MB)
    nm = subprocess.run(["arm-none-eabi-nm", "-S", "--size-sort", "mcu/pg.o"], cwd=precision, capture_output=True,
                        text=True, check=True).stdout.split()
    assert int(nm[-3], 16) < 256 * 1024
    codegen("grasp", "--example", "precision-grasp", "--blocks", "G,J,Q,U", "--name", "pg", "--structure",
            "K_c=diagonal,K_q=diagonal", "--out", str(precision))  # mcu/ is a build product: regenerated over
    subprocess.run(["make", "-s", "clean"], cwd=precision, check=True)
    assert not (precision / "mcu").exists()


def test_stack_awk_sums_the_deepest_chain(tmp_path, precision):
    """stack.awk on a call graph as gcc writes it: the deepest chain, a library call not counted,
    an indirect call making the figure a lower bound."""
    if shutil.which("awk") is None:
        pytest.skip("no awk on this machine")
    (tmp_path / "a.ci").write_text('''graph: { title: "a.c"
node: { title: "a.c:leaf" label: "leaf\\na.c:3:15\\n152 bytes (static)" }
node: { title: "sqrt" label: "sqrt\\nmath.h:112:15" shape : ellipse }
edge: { sourcename: "a.c:leaf" targetname: "sqrt" label: "a.c:3:133" }
node: { title: "a.c:mid" label: "mid\\na.c:4:15\\n24 bytes (static)" }
edge: { sourcename: "a.c:mid" targetname: "a.c:leaf" label: "a.c:4:70" }
node: { title: "entry" label: "entry\\na.c:5:5\\n56 bytes (static)" }
edge: { sourcename: "entry" targetname: "a.c:leaf" label: "a.c:4:70" }
edge: { sourcename: "entry" targetname: "a.c:mid" label: "a.c:4:83" }
node: { title: "other" label: "other\\na.c:6:5\\n8 bytes (static)" }
edge: { sourcename: "other" targetname: "__indirect_call" label: "a.c:6:74" }
}
''')
    done = subprocess.run(["awk", "-v", "roots=entry other none", "-f", str(precision / "stack.awk"), "a.ci"],
                          cwd=tmp_path, capture_output=True, text=True, check=True).stdout
    assert "  entry: 232 bytes: entry > mid > leaf\n" in done
    assert "  other: 8 bytes or more (recursion, an indirect call or a dynamic frame): other\n" in done
    assert "  none: not in the call graphs\n" in done and "library functions): sqrt" in done


def heap_bytes(stderr: str) -> int:
    return int(re.search(r"total heap usage: [\d,]+ allocs, [\d,]+ frees, ([\d,]+) bytes allocated", stderr)
               .group(1).replace(",", ""))


VALGRIND_RUN = "RUN=valgrind --error-exitcode=1 --leak-check=full"


@pytest.fixture(scope="module")
def feet(tmp_path_factory):
    """TALOS on its feet with the force stage (DAQP), its test programs run under valgrind."""
    out = tmp_path_factory.mktemp("mcu") / "tf"
    codegen("humanoid", "--robot", "talos", "--contacts", "feet", "--forces", "min_norm", "--outputs", "f:q_r",
            "--structure", "K_c=diagonal,K_q=diagonal", "--no-com", "--name", "tf", "--out", str(out))
    subprocess.run(["make", "-s", "test_tf", "test_tf_forces"], cwd=out, check=True, capture_output=True)
    runs = {p: subprocess.run(["valgrind", "--error-exitcode=1", "--leak-check=full", f"./{p}"], cwd=out,
                              capture_output=True, text=True) for p in ("test_tf", "test_tf_forces")}
    return out, runs


@pytest.mark.slow
@no_valgrind
def test_a_force_folder_runs_clean_under_valgrind_and_allocates_what_the_readme_says(feet):
    """No invalid read or write, no uninitialized value in either test program (leaks: below); the
    heap of the force test program is its state, DAQP's workspace as the README states it
    (codegen.footprint.daqp_heap) and stdio's buffer; and the force stage cross-compiles clean."""
    out, runs = feet
    for program, run in runs.items():
        assert "PASS: 0 failure(s)" in run.stdout, (program, run.stdout[-2000:])
        assert not re.search(r"Invalid (read|write)|uninitialised|Conditional jump", run.stderr), run.stderr[-3000:]
    assert "All heap blocks were freed -- no leaks are possible" in runs["test_tf"].stderr
    state = host_sizeof(out, "tf_forces.h", "tf_forces_state", out.parent)
    daqp = readme_bytes(out, "heap DAQP allocates once")
    assert daqp == footprint.daqp_heap(24, 40, footprint.daqp_settings((out / "daqp_types.h").read_text()))
    heap = heap_bytes(runs["test_tf_forces"].stderr)
    assert heap - state - daqp in (0, 1024, 4096, 8192), (heap, state, daqp)  # stdio buffers its output once
    if CROSS is not None:  # the force stage and DAQP cross-compile clean too; sizeof(state) on the target
        size = make_size(out)
        assert size["data"] == 0 and size["bss"] == 0
        assert {"tf_eval", "tf_forces_init", "tf_step"} <= set(size["stacks"])
        target = int(re.search(r"sizeof\(tf_forces_state\) on this target: (\d+) bytes", size["stdout"]).group(1))
        assert readme_bytes(out, "`tf_forces_state`") < target < state  # 4-byte pointers in DAQP's structs


@pytest.mark.slow
@no_valgrind
def test_the_force_stage_frees_all_it_allocates(feet):
    """NAME_forces_free releases DAQP's LDP arrays and its workspace (11,712 bytes were lost here
    when it freed the workspace alone)."""
    _, runs = feet
    assert runs["test_tf_forces"].returncode == 0, runs["test_tf_forces"].stderr[-3000:]
    assert "All heap blocks were freed -- no leaks are possible" in runs["test_tf_forces"].stderr


@pytest.mark.slow
@no_valgrind
def test_an_allegro_folder_runs_clean_under_valgrind(tmp_path):
    out = tmp_path / "allegro"
    codegen("grasp", "--robot", "allegro_right_hand", "--out", str(out))
    done = subprocess.run(["make", "-s", "check", VALGRIND_RUN], cwd=out, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert "PASS: 0 failure(s)" in done.stdout and "ERROR SUMMARY: 0 errors" in done.stderr
    assert "All heap blocks were freed -- no leaks are possible" in done.stderr
