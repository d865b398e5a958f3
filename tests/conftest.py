import os

# one BLAS thread per test process: the suite runs a process per core (pytest-xdist), and small
# solves on several threads each are slower, not faster; set before numpy is imported anywhere
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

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
