"""Embedded C evaluators for canonical forms, generated through CasADi and Jinja2.

    codegen.generate(cf, sizes=..., structure=..., outputs=..., name=..., out_dir=...)
    ev = codegen.load(out_dir); ev(params).named("controllable_internal_forces")
    f = codegen.compile_function(casadi_function, work_dir); outs = f(x, p)   # any CasADi function in C: one array per input

``graph`` lowers a canonical form to a CasADi function (solves, never inverses); ``emit``
writes the C sources from the templates; ``build`` compiles and loads them (``toolchain``: the
compiler, each library built once); ``lanes`` derives the host-only batch across SIMD lanes.
"""

from .build import CompiledEvaluator, load, read_manifest
from .emit import generate
from .function import compile_function

__all__ = ["generate", "load", "read_manifest", "CompiledEvaluator", "compile_function"]
