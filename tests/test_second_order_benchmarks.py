"""The benchmark certificates that the second-order test makes certifiable pass ``recheck``
and a dense sampling check of their conditions (slow: verify + arb re-check)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import symbarrier
from symbarrier.certificate import Certificate
from symbarrier.conditions.band import band_and_gradient, sample_band
from symbarrier.conditions.from_certificate import certificate_queries
from symbarrier.system.sets import Box
from symbarrier.verifiers.recheck import recheck_certificate

ROOT = Path(__file__).resolve().parents[1]
#: the benchmarks that certify with the second-order test (measured; hi_ord_8 with the
#: separation SDP candidate, synth/sdp.py; the quadrotor with the dual bound and the
#: third-order form, docs/verifier.md); the cart-pole's arb re-check takes 20-40 s on the
#: shared 2-core machine, the quadrotor's several minutes (docs/benchmarks.md)
CERTIFIED = ("hi_ord_4", "hi_ord_6", "hi_ord_8", "cartpole_tanh", "quadrotor2d_tanh")


def _sample_region(q, rng, count=20000):
    """Points of the query's region: projected onto the band when it has one."""
    pts = []
    for lo, hi in q.search:
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        if q.band_sx is not None:
            pts.append(sample_band(band_and_gradient(q.x, q.band_sx), lo, hi, rng, count))
        elif q.include:    # e.g. U ∩ domain: sample the (small) set itself
            pts.append(q.include[0].sample(rng, count, Box(lo, hi)))
        else:
            pts.append(rng.uniform(lo, hi, size=(count // len(q.search) + 1, lo.size)))
    X = np.concatenate(pts)
    return X[q.in_region(X, band_tol=1e-8)]


@pytest.mark.slow
@pytest.mark.parametrize("name", CERTIFIED)
def test_benchmark_certificate_rechecks_and_samples_clean(name, tmp_path):
    path = ROOT / "models/benchmarks" / f"{name}.yaml"
    out = tmp_path / "cert.json"
    cert = symbarrier.verify(path, seed=0, seconds=300, certificate=out)
    assert cert.safe, cert.message
    spec = symbarrier.load_model(path)
    report = recheck_certificate(spec, Certificate.load(out))
    assert report.ok, report.text()
    rng = np.random.default_rng(1)
    for q in certificate_queries(spec, Certificate.load(out)):
        X = _sample_region(q, rng)
        assert len(X) > 100, q.name
        bad, g = q.violations(X, band_tol=1e-8)
        assert not bad.any(), (q.name, X[bad][:3], g[bad][:3])
