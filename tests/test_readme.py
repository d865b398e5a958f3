"""Every Python snippet of the README runs, in order, in one namespace (as a reader pasting
them into one session would), in a scratch folder."""

import re
from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"


def snippets() -> list:
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def test_the_readme_has_python_snippets():
    assert len(snippets()) >= 4


def test_every_readme_snippet_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    namespace = {}
    for i, code in enumerate(snippets()):
        exec(compile(code, f"README snippet {i + 1}", "exec"), namespace)  # our own README, not user input
    assert namespace["ev"].batch(namespace["stacked"]).status.tolist() == [0] * 100
