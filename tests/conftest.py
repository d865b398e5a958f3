import os
import subprocess
import sys
from pathlib import Path

# one BLAS thread per test process: the suite runs a process per core (pytest-xdist), and small
# solves on several threads each are slower, not faster; set before numpy is imported anywhere
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import pytest
from hypothesis import HealthCheck, settings

# Derivations are cached per model, so examples are cheap; keep CI bounded and reproducible.
settings.register_profile("ci", max_examples=25, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("dev", max_examples=60, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
# fresh random examples (not derandomized), more of them: HYPOTHESIS_PROFILE=fresh python -m pytest
settings.register_profile("fresh", max_examples=200, deadline=None, derandomize=False,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))



@pytest.fixture(scope="session")
def docs_site(tmp_path_factory):
    """The documentation site, built once per session (per worker) without executing the notebooks
    (``docs/build.py --no-execute``): (its folder, the build's CompletedProcess)."""
    out = tmp_path_factory.mktemp("docs-site") / "html"
    build = Path(__file__).resolve().parent.parent / "docs" / "build.py"
    r = subprocess.run([sys.executable, str(build), "--no-execute", "--out", str(out)],
                       capture_output=True, text=True, timeout=900)
    return out, r
