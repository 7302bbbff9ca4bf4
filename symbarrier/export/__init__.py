"""Exported artifacts: SMT-LIB2 files in dReal's dialect (:mod:`.smt2`) and their reader
(:mod:`.smt2_reader`), which answers them with the built-in verifier."""

from .smt2 import DREAL, Dialect, Header, export_queries, header_for, query_to_smt2, smt_number

__all__ = ["DREAL", "Dialect", "Header", "export_queries", "header_for", "query_to_smt2",
           "smt_number"]
