"""Embedded C evaluators for canonical forms (CasADi + Jinja2). Filled in by the codegen issue."""
