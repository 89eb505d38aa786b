"""The CMA-ES polish of the default search: a (μ/μ_w, λ) CMA-ES from one point, in the box.

It ranks its samples by Deb's feasibility-first rule (less violation, then lower f), works in
box-normalised coordinates, clips samples outside the box before they are evaluated and learns
from the clipped steps. It stops when its budget is spent or the step falls below
:data:`SIGMA_STOP` of the box.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from workcycle.optimizer.search.swarm import spread

__all__ = ["SIGMA_STOP", "cma_polish"]

#: The polish ends when its step size σ falls below this fraction of the box width.
SIGMA_STOP = 1e-12


def cma_polish(evaluate: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
               log: Callable[[float], None], start: np.ndarray, lo: np.ndarray, hi: np.ndarray,
               rng: np.random.Generator, budget: int, sigma0: float) -> None:
    """Polish ``start`` with at most ``budget`` evaluations.

    Args:
      evaluate: (λ, d) points -> ((λ,) f, (λ,) total violation), the search's own bookkeeping
        (it keeps the best point seen).
      log: called after every generation with the spread of its samples (:func:`spread`).
      start: (d,) the point to polish, in the box.
      lo, hi: (d,) the box.
      rng: the only source of randomness.
      budget: most evaluations; a generation of λ = 4 + ⌊3·ln d⌋ samples runs only in full.
      sigma0: the initial step σ, as a fraction of the box width.
    """
    d = lo.size
    width = np.where(hi > lo, hi - lo, 1.0)
    lam = 4 + int(3 * np.log(d))
    mu = lam // 2
    w = np.log(mu + 0.5) - np.log(np.arange(1, mu + 1))
    w /= w.sum()
    mueff = 1.0 / np.sum(w**2)
    cc = (4 + mueff / d) / (d + 4 + 2 * mueff / d)
    cs = (mueff + 2) / (d + mueff + 5)
    c1 = 2 / ((d + 1.3) ** 2 + mueff)
    cmu = min(1 - c1, 2 * (mueff - 2 + 1 / mueff) / ((d + 2) ** 2 + mueff))
    damps = 1 + 2 * max(0.0, np.sqrt((mueff - 1) / (d + 1)) - 1) + cs
    chin = np.sqrt(d) * (1 - 1 / (4 * d) + 1 / (21 * d * d))
    m = (start - lo) / width
    sigma = sigma0
    cov = np.eye(d)
    pc = np.zeros(d)
    ps = np.zeros(d)
    spent = 0
    gen = 0
    while spent + lam <= budget and sigma > SIGMA_STOP:
        gen += 1
        ev, basis = np.linalg.eigh(cov)
        dd = np.sqrt(np.maximum(ev, 1e-30))
        y = (rng.standard_normal((lam, d)) * dd) @ basis.T
        cand_n = np.clip(m + sigma * y, 0.0, 1.0)
        cf, cv = evaluate(lo + cand_n * width)
        spent += lam
        order = np.lexsort((cf, cv))
        ysel = (cand_n[order[:mu]] - m) / sigma
        m_old = m
        m = m + sigma * (w @ ysel)
        yw = (m - m_old) / sigma
        invsqrt = basis @ np.diag(1 / dd) @ basis.T
        ps = (1 - cs) * ps + np.sqrt(cs * (2 - cs) * mueff) * (invsqrt @ yw)
        hsig = np.linalg.norm(ps) / np.sqrt(1 - (1 - cs) ** (2 * gen)) / chin < 1.4 + 2 / (d + 1)
        pc = (1 - cc) * pc + hsig * np.sqrt(cc * (2 - cc) * mueff) * yw
        cov = ((1 - c1 - cmu) * cov + c1 * (np.outer(pc, pc) + (not hsig) * cc * (2 - cc) * cov)
               + cmu * (ysel.T * w) @ ysel)
        cov = (cov + cov.T) / 2
        sigma *= np.exp((cs / damps) * (np.linalg.norm(ps) / chin - 1))
        log(spread(lo + cand_n * width, lo, hi))
