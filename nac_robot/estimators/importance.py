r"""Importance weights for reusing rollouts of earlier policies, and their effective sample size.

A rollout :math:`\tau_m` drawn under policy :math:`\pi_{k(m)}` is an exact sample of the current
policy :math:`\pi` after weighting with :math:`\pi(\tau_m)/\pi_{k(m)}(\tau_m)`. When the memory
holds rollouts of K policies (``n_k`` of each), the *mixture* (balance-heuristic, Veach & Guibas
1995) weight :math:`w_m = \pi(\tau_m)/\sum_k (n_k/N)\,\pi_k(\tau_m)` treats the whole memory as one
sample of the mixture :math:`q = \sum_k (n_k/N)\,\pi_k`; it is never larger than ``N / n_{k(m)}``
times the plain weight's bound and removes most of its variance when neighbouring policies overlap.
The self-normalised weights :math:`\bar w_m = w_m / \sum_j w_j` give consistent weighted averages
(and a consistent weighted regression, Eq. 12).

Effective sample size (Kong 1992): :math:`\mathrm{ESS} = (\sum_m w_m)^2/\sum_m w_m^2`. For a
Gaussian policy moved by a KL divergence :math:`\delta`, the log weight of a single old sample has
variance :math:`2\delta` (to second order) and :math:`\mathrm{ESS}/N \approx e^{-2\delta}`.
"""

from __future__ import annotations

import numpy as np

from nac_robot.errors import InvalidInputError


def _logsumexp(x: np.ndarray, axis: int) -> np.ndarray:
    top = np.max(x, axis=axis, keepdims=True)
    top = np.where(np.isfinite(top), top, 0.0)
    return np.squeeze(top, axis=axis) + np.log(np.sum(np.exp(x - top), axis=axis))


def mixture_log_weights(
    log_target: np.ndarray, log_sources: np.ndarray, source_counts: np.ndarray
) -> np.ndarray:
    """Log balance-heuristic weights ``log pi(tau_m) - log sum_k (n_k/N) pi_k(tau_m)``, ``(M,)``.

    Args:
        log_target: ``(M,)`` ``log pi(tau_m)`` under the policy the weights are for.
        log_sources: ``(M, K)`` ``log pi_k(tau_m)`` under each policy that drew rollouts of the
            memory (the same additive constant as ``log_target``).
        source_counts: ``(K,)`` how many of the M rollouts each policy drew (> 0, sum M).
    """
    lt = np.asarray(log_target, dtype=float)
    ls = np.asarray(log_sources, dtype=float)
    n = np.asarray(source_counts, dtype=float)
    if lt.ndim != 1 or ls.shape != (lt.size, n.size):
        raise InvalidInputError(
            f"log_target (M,), log_sources (M, K), source_counts (K,) expected; got {lt.shape}, "
            f"{ls.shape}, {n.shape}"
        )
    if np.any(n <= 0) or not np.isclose(n.sum(), lt.size):
        raise InvalidInputError(f"source_counts must be > 0 and sum to M = {lt.size}, got {n}")
    if not (np.all(np.isfinite(lt)) and np.all(np.isfinite(ls))):
        raise InvalidInputError("log-likelihoods must be finite")
    return lt - _logsumexp(ls + np.log(n / n.sum())[None, :], axis=1)


def normalised_weights(log_weights: np.ndarray) -> np.ndarray:
    """Self-normalised weights ``w_m / sum_j w_j`` (sum 1) from log weights, ``(M,)``."""
    lw = np.asarray(log_weights, dtype=float)
    if lw.ndim != 1 or lw.size == 0 or not np.all(np.isfinite(lw)):
        raise InvalidInputError(
            f"log weights must be a finite non-empty (M,) array, got {lw.shape}"
        )
    w = np.exp(lw - lw.max())
    return w / w.sum()


def effective_sample_size(log_weights: np.ndarray) -> float:
    """Kong's ESS ``(sum w)^2 / sum w^2`` of the weights ``exp(log_weights)``, in ``[1, M]``."""
    return float(1.0 / np.sum(normalised_weights(log_weights) ** 2))


def truncated_log_weights(log_weights: np.ndarray, max_ratio: float) -> np.ndarray:
    """Log weights capped at ``max_ratio`` times their mean (truncated importance sampling,
    Ionides 2008, who takes ``max_ratio = sqrt(M)``): bounded variance for a small bias."""
    if not (np.isfinite(max_ratio) and max_ratio >= 1.0):
        raise InvalidInputError(f"max_ratio must be >= 1, got {max_ratio}")
    lw = np.asarray(log_weights, dtype=float)
    return np.log(np.minimum(normalised_weights(lw), max_ratio / lw.size))
