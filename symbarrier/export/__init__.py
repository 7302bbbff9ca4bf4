"""Exported artifacts: the SMT-LIB2 printer (:mod:`.printer`), its dialects derived from the
op table (:mod:`.dialects`: dReal's, cvc5's) and the reader (:mod:`.reader`) that turns a
script back into verifier queries.  Answering a script is the verifiers' job
(:mod:`symbarrier.verifiers.smt2_solve`)."""

from .dialects import CVC5, DREAL, Dialect
from .printer import Header, export_queries, header_for, query_to_smt2, smt_number

__all__ = ["CVC5", "DREAL", "Dialect", "Header", "export_queries", "header_for",
           "query_to_smt2", "smt_number"]
