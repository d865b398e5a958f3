"""The symbolic-numeric core: block systems, the non-commutative normal form of block
expressions, the algebras GEROME-B runs on, GEROME-B itself, derivations and their numeric
evaluation, the dense reference, parameter binding, sizes and the tolerance policy.

Nothing here knows which model built a system, how a formula is printed, or where the numbers
come from.
"""
