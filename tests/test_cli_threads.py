"""The command line runs numpy's BLAS with one thread unless the user chose a count."""

from __future__ import annotations

import os
import subprocess
import sys

from symbarrier.cli import BLAS_THREAD_VARIABLES, main


def test_main_sets_one_blas_thread_and_keeps_the_users_choice(monkeypatch, capsys):
    for key in BLAS_THREAD_VARIABLES:
        monkeypatch.delenv(key, raising=False)
    monkeypatch.setenv("MKL_NUM_THREADS", "3")
    assert main(["backends"]) == 0
    capsys.readouterr()
    assert os.environ["OPENBLAS_NUM_THREADS"] == "1" and os.environ["OMP_NUM_THREADS"] == "1"
    assert os.environ["MKL_NUM_THREADS"] == "3"


def test_the_setting_is_made_before_numpy_loads():
    """In a fresh process ``main`` runs before numpy is imported, so the setting applies."""
    code = ("import sys, os\n"
            "for k in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS'):\n"
            "    os.environ.pop(k, None)\n"
            "import symbarrier.cli as c\n"
            "assert 'numpy' not in sys.modules\n"
            "c.single_blas_thread()\n"
            "import numpy\n"
            "print(os.environ['OPENBLAS_NUM_THREADS'])\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "1"
