"""Verifiers: the plug-in base class and registry, the built-in branch-and-prune, the rigorous
re-check, and the optional dReal and cvc5 back-ends (each imported only in its own module).
"""
