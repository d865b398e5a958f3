"""The printed derivations and the generated C against the golden files in ``tests/golden/``.

The golden files were written by an earlier version of the code (``python tests/golden.py
--update``); a change to elimination, factoring, printing or lowering fails here with the diff,
and is accepted by regenerating them and reviewing the diff in the commit.
"""

import golden


def test_printed_derivations_match_the_golden_files():
    diffs = golden.differences(golden.derivations(), {k: v for k, v in golden.expected().items()
                                                     if k.startswith("derive/")})
    assert not diffs, "\n\n".join(diffs[:5]) + f"\n({len(diffs)} files differ; see tests/golden.py)"


def test_generated_c_matches_the_golden_files():
    diffs = golden.differences(golden.generated(), {k: v for k, v in golden.expected().items()
                                                   if k.startswith("codegen/")})
    assert not diffs, "\n\n".join(diffs[:5]) + f"\n({len(diffs)} files differ; see tests/golden.py)"
