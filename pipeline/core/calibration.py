"""Calibration to a new person from k of their own demos: a per-person bias on obstacles.

People differ most in how often they move an obstacle rather than go through a gap
(the test participants: 0.30 to 0.84 of rows). The learned selector scores each candidate path; a
calibrated selector adds `bias * (obstacles the path moves)` to those scores, with the bias
that best reproduces the person's k calibration demos (the mean s_HLP of its choices on
them; none if no bias does better, otherwise the middle of the run of equally good biases
nearest to none; k = 0 gives none). This changes the protocol, as the test
person's own demos are used, so it is reported apart from Table I. Pure numpy.
"""

from __future__ import annotations

import numpy as np

BIASES = np.round(np.linspace(-1.0, 1.0, 81), 3)  # the grid searched, in selector-score units


def chosen_s_hlp(trial: np.ndarray, s_hlp: np.ndarray, biased: np.ndarray) -> np.ndarray:
    """(biases, trials) s_HLP of each trial's best candidate under every bias row of
    `biased` ((biases, n) candidate scores); candidates sorted by trial, first best wins."""
    starts = np.flatnonzero(np.r_[True, trial[1:] != trial[:-1]])
    out = np.empty((len(biased), len(starts)))
    ends = np.r_[starts[1:], len(trial)]
    for j, (a, b) in enumerate(zip(starts, ends, strict=True)):
        out[:, j] = s_hlp[a + np.argmax(biased[:, a:b], axis=1)]
    return out


def fit_bias(trial, score, objects, s_hlp, biases=BIASES) -> float:
    """The bias (from `biases`) whose choices score the highest mean s_HLP on these
    calibration trials (see the module's rule for ties); 0 for no trials. Inputs are per
    candidate, sorted by trial."""
    if len(trial) == 0:
        return 0.0
    biased = score[None, :] + biases[:, None] * objects[None, :]
    mean = chosen_s_hlp(trial, s_hlp, biased).mean(axis=1)
    best = mean >= mean.max() - 1e-12
    if best[np.argmin(np.abs(biases))]:  # no bias fits as well as any: keep none
        return 0.0
    # The run of equally good biases nearest to 0, and its middle (a margin either side).
    nearest = np.flatnonzero(best)[np.argmin(np.abs(biases[best]))]
    lo = hi = nearest
    while lo > 0 and best[lo - 1]:
        lo -= 1
    while hi < len(best) - 1 and best[hi + 1]:
        hi += 1
    return float(biases[(lo + hi) // 2])


def score_with_bias(trial, score, objects, s_hlp, bias: float) -> np.ndarray:
    """(trials,) s_HLP of each trial's choice with `bias` added per moved obstacle."""
    biased = (score + bias * objects)[None, :]
    return chosen_s_hlp(trial, s_hlp, biased)[0]
