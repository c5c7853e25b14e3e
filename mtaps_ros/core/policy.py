"""Policy Shaping (Griffith et al. 2013): the Q-policy, the feedback policy, their product, and the choice.

Every function works on the last axis (actions) and broadcasts over any leading batch axes. Reductions call
the ufuncs' reduce/accumulate directly (what max/sum/cumsum call, minus the wrappers: the runner's hot path)."""
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike


def boltzmann_weights(q: ArrayLike, tau: float) -> np.ndarray:
    """exp((Q - max Q) / tau): pi_R before normalising, shifted by the max so that it never overflows."""
    q = np.asarray(q, dtype=float)
    weights = q - np.maximum.reduce(q, axis=-1, keepdims=True)
    weights /= tau
    return np.exp(weights, out=weights)


def boltzmann(q: ArrayLike, tau: float) -> np.ndarray:
    """pi_R = softmax(Q / tau)."""
    weights = boltzmann_weights(q, tau)
    return weights / weights.sum(axis=-1, keepdims=True)


def feedback_policy(delta: ArrayLike, confidence: float) -> np.ndarray:
    """pi_F = C^delta / (C^delta + (1-C)^delta), exact at C in {0, 1} and for any delta, never NaN.

    Written as a logistic of delta * logit(C), which is the same ratio without overflow."""
    delta = np.asarray(delta, dtype=float)
    c = float(confidence)
    if c >= 1.0 or c <= 0.0:
        sign = np.sign(delta) if c >= 1.0 else -np.sign(delta)
        return 0.5 + 0.5 * sign
    x = delta * (np.log(c) - np.log1p(-c))
    e = np.exp(-np.abs(x))
    return np.where(x >= 0, 1.0 / (1.0 + e), e / (1.0 + e))


def shaped_policy(q: ArrayLike, deltas: Sequence[np.ndarray] | np.ndarray, tau: float,
                  confidence: float) -> np.ndarray:
    """pi = normalise(pi_R * prod_n pi_F(delta_n)); where the product is all zero, pi = pi_R.

    `deltas` holds one row of feedback per present teacher, stacked on a leading axis (N, ..., A) or as a
    sequence (N = 0: pi = pi_R). pi_R's normaliser cancels, so the product starts from the unnormalised
    Boltzmann weights; one reduce multiplies the factors in order, pi_R first, as a loop over teachers would."""
    weights = boltzmann_weights(q, tau)
    if len(deltas) == 1:  # the usual case, and the headless runner's: no stack to build
        product = weights * feedback_policy(deltas[0], confidence)
    elif len(deltas):
        factors = feedback_policy(deltas, confidence)
        product = np.multiply.reduce(np.concatenate((weights[None], factors)), axis=0)
    else:
        product = weights
    total = np.add.reduce(product, axis=-1, keepdims=True)
    if np.minimum.reduce(total, axis=None) > 0:  # the usual case: no fallback, so one sum serves
        return product / total
    product = np.where(total > 0, product, weights)
    return product / product.sum(axis=-1, keepdims=True)


def exploration(theta: float, u_explore: ArrayLike, u_pick: ArrayLike,
                num_actions: int) -> tuple[np.ndarray, np.ndarray]:
    """(explores, uniform action): with probability theta the action is uniform. Elementwise, so the runner
    draws a whole episode's at once."""
    u_explore, u_pick = np.asarray(u_explore), np.asarray(u_pick)
    return u_explore < theta, np.minimum((u_pick * num_actions).astype(np.int64), num_actions - 1)


def greedy_pick(pi: np.ndarray, u_pick: ArrayLike) -> np.ndarray:
    """The first action whose cumulative pi exceeds u_pick."""
    cumulative = np.add.accumulate(pi, axis=-1)
    return np.minimum(np.add.reduce(cumulative <= np.asarray(u_pick)[..., None], axis=-1), pi.shape[-1] - 1)


def choose_action(pi: ArrayLike, theta: float, u_explore: ArrayLike, u_pick: ArrayLike) -> np.ndarray:
    """With probability theta a uniform action, else the first whose cumulative pi exceeds u_pick."""
    pi = np.asarray(pi)
    explores, random_action = exploration(theta, u_explore, u_pick, pi.shape[-1])
    return np.where(explores, random_action, greedy_pick(pi, u_pick))
