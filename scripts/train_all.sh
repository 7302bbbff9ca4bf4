#!/usr/bin/env bash
# Regenerate the twelve Dubins controllers of the paper's Table 1 (Tuncali et al., DAC 2018, §4.2)
# and check each one for certifiability (see docs/training.md).
#
#   scripts/train_all.sh                 # all sizes, seed 0
#   SIZES="10 20" SEED=3 scripts/train_all.sh
#   PYTHON=/tmp/probe/bin/python scripts/train_all.sh
#
# Writes, for each N:
#   models/dubins/dubins_tansig_<N>.yaml                      verification model
#   models/dubins/controllers/dubins_tansig_<N>.yaml          network (symbarrier-network: 1)
#   models/dubins/controllers/dubins_tansig_<N>.history.json  training history (Fig. 3)
# then prints the certifiability / validation table (markdown) on stdout.
# Training is single-process numpy; run it niced on a shared machine.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON="${PYTHON:-python}"
SEED="${SEED:-0}"
SIZES="${SIZES:-10 20 40 50 70 80 90 100 300 500 700 1000}"
export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"
# one BLAS thread: the population simulation is memory-bound and the machine is shared
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1

# CHECK_ONLY=1 skips the training and only re-runs the checks on the existing files
[ "${CHECK_ONLY:-0}" = 1 ] || for N in $SIZES; do
  nice -n 10 "$PYTHON" -m symbarrier.train.cli train \
    --neurons "$N" --seed "$SEED" --iterations 50 --population 152 \
    --out "models/dubins/controllers/dubins_tansig_${N}.yaml" \
    --model-out "models/dubins/dubins_tansig_${N}.yaml"
done

SIZES="$SIZES" nice -n 10 "$PYTHON" - <<'PY'
"""Certifiability and validation checks of the trained controllers (docs/training.md)."""
import json, os
import numpy as np
from symbarrier.train import dubins

print("| N | params | CMA | train s | cost | grid: in X0 | left avoidably | max du/dd, du/dth | W = a d^2 + b d th + c th^2 (a, b, c) | W pos. def. | worst dW/dt | at (d, th) |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|")
val = []
for n in map(int, os.environ["SIZES"].split()):
    h = json.load(open(f"models/dubins/controllers/dubins_tansig_{n}.history.json"))
    w = np.array(h["snapshots"][-1]["parameters"])
    g = dubins.grid_check(w, n)
    lc = dubins.quadratic_lie_check(w, n)
    v = dubins.validate_random_paths(w, n)
    cov = "diag" if h["config"]["use_diagonal"] else "full"
    gd, gt = np.linspace(-5, 5, 401), np.linspace(-dubins.DOMAIN_THETA, dubins.DOMAIN_THETA, 401)
    GD, GT = np.meshgrid(gd, gt)
    U = dubins.control(w, n, GD.ravel(), GT.ravel()).reshape(GD.shape)
    slope_d = np.abs(np.diff(U, axis=1)).max() / (gd[1] - gd[0])
    slope_t = np.abs(np.diff(U, axis=0)).max() / (gt[1] - gt[0])
    a, b, c = lc.coefficients
    print(f"| {n} | {4*n+1} | {cov} | {h['seconds']:.1f} | {h['cost']:.4g} | {g.converged:.3f} "
          f"| {g.left_avoidably} | {slope_d:.3g}, {slope_t:.3g} | ({a:.4f}, {b:.4f}, {c:.4f}) "
          f"| {'yes' if lc.positive_definite else 'NO'} | {lc.worst_lie:.4g} "
          f"| ({lc.worst_point[0]:.3f}, {lc.worst_point[1]:.3f}) |", flush=True)
    val.append((n, v))
print()
print("| N | paths | mean RMS d_err [m] | p95 of max abs d_err after 5 s [m] | mean RMS theta_err [rad] | mean end distance [m] | mean abs du per step |")
print("|---|---|---|---|---|---|---|")
for n, v in val:
    print(f"| {n} | {v.paths} | {v.rms_d:.3f} | {v.max_d_p95:.3f} | {v.rms_theta:.3f} | {v.end_distance:.3f} | {v.mean_abs_du:.3f} |")
PY
