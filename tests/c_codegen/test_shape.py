"""shape="auto": the flop estimate of the scalar lowering against the instruction count CasADi
reports, and a large system sent to compact code without flattening it first."""

import pytest

import codegen
import fundamental as F
from codegen import emit, graph

CASES = [
    (F.models.grasp("soft_synergy_elastic", preload=False), {"n_c": 12, "n_q": 16, "n_s": 2},
     {"K_c": "diagonal", "K_q": "diagonal", "K_sigma": "diagonal"}),
    (F.models.grasp("soft_synergy_elastic", preload=True), {"n_c": 9, "n_q": 8, "n_s": 2}, None),
    (F.models.grasp("elastic", preload=True, n_w=3), {"n_c": 4, "n_q": 4}, {"K_q": "symmetric"}),
    (F.models.humanoid(), {"n_c": 12, "n_q": 10}, {"K_c": "diagonal"}),
    (F.models.grasp("soft_synergy", preload=True), {"n_c": 10, "n_q": 6, "n_s": 2}, None),
]


@pytest.mark.parametrize("system, sizes, structure", CASES)
def test_the_estimate_is_within_the_margin_of_the_instruction_count(system, sizes, structure):
    cf = F.canonical_form(system)
    est = graph.estimated_flops(cf, sizes, structure, "all")
    fn, _ = graph.build(cf, sizes, structure, "all", "sx")
    ratio = fn.n_instructions() / est
    assert 1 / emit.AUTO_ESTIMATE_MARGIN < ratio < emit.AUTO_ESTIMATE_MARGIN, ratio


def test_a_large_system_is_not_flattened_to_learn_it_is_large(tmp_path, monkeypatch):
    built = []
    real = graph.build

    def spy(cf, sizes, structure, outputs, shape, name):
        built.append(shape)
        return real(cf, sizes, structure, outputs, shape, name)
    monkeypatch.setattr(graph, "build", spy)
    cf = F.canonical_form(F.models.grasp("soft_synergy_elastic", preload=True))
    out = codegen.generate(cf, {"n_c": 200, "n_q": 16, "n_s": 2}, name="big", out_dir=tmp_path / "big")
    assert built == ["kernel"] and codegen.read_manifest(out)["shape"] == "kernel"
