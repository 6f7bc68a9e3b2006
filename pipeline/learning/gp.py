"""Ra's Gaussian-process regressor (docs/algorithm.md §7.4): MATLAB fitrgp's defaults,
approximately, and fast enough to fit ten per fold in seconds."""

from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.optimize
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.gaussian_process.kernels import RBF, WhiteKernel
from sklearn.gaussian_process.kernels import ConstantKernel as Constant

_BOUNDS = ((1e-6, 1e3), (1e-3, 1e3), (1e-9, 1e1))  # constant, length scale, noise variance
_JITTER = 1e-10  # scikit-learn's default `alpha` on the kernel's diagonal


def _sq_dist(x: np.ndarray) -> np.ndarray:
    """|x_i - x_j|^2 of every pair of rows, in place of one Gram matrix (no n x n temporaries)."""
    sq = np.einsum("ij,ij->i", x, x)
    d2 = x @ x.T
    d2 *= -2.0
    d2 += sq[:, None]
    d2 += sq[None, :]
    return np.maximum(d2, 0.0, out=d2)


def _se(d2: np.ndarray, constant: float, length: float) -> np.ndarray:
    """constant * exp(-d2 / (2 length^2)), overwriting `d2`."""
    d2 *= -0.5 / length**2
    np.exp(d2, out=d2)
    d2 *= constant
    return d2


def _max_likelihood(x: np.ndarray, y: np.ndarray, start: tuple) -> np.ndarray:
    """log (constant, length scale, noise variance) of constant * SE + white noise, by
    L-BFGS-B on the exact log marginal likelihood and its gradient, from `start`, within
    `_BOUNDS`: what scikit-learn's GaussianProcessRegressor optimiser does, in one third of
    its time (the squared distances are computed once, the inverse from the Cholesky factor).
    """
    d2 = _sq_dist(x)
    n = len(y)

    def objective(theta):
        # n x n arrays are written in place (each new one costs its page faults); every
        # value is the same, computed in the same order, as with fresh arrays
        constant, length, noise = np.exp(theta)
        e = np.multiply(d2, -0.5)
        e /= length**2
        np.exp(e, out=e)
        k = constant * e
        k[np.diag_indices(n)] += noise + _JITTER
        try:
            chol, info = scipy.linalg.lapack.dpotrf(k, lower=1, clean=1, overwrite_a=1)
            if info != 0:
                raise np.linalg.LinAlgError
        except np.linalg.LinAlgError:
            return np.inf, np.zeros(3)
        alpha = scipy.linalg.cho_solve((chol, True), y, check_finite=False)
        log_det = 2 * np.log(np.diag(chol)).sum()
        inv, _ = scipy.linalg.lapack.dpotri(chol, lower=1, overwrite_c=1)  # chol is gone
        inv += np.tril(inv, -1).T  # the upper triangle is zero (dpotrf's clean): symmetric
        a = np.outer(alpha, alpha)
        a -= inv  # d lml / d K, times 2
        trace = np.trace(a)
        a *= e
        total = a.sum()
        a *= d2
        grad = 0.5 * np.array([constant * total, constant * a.sum() / length**2, noise * trace])
        lml = -0.5 * (y @ alpha + log_det + n * np.log(2 * np.pi))
        return -lml, -grad

    result = scipy.optimize.minimize(
        objective, np.log(start), method="L-BFGS-B", jac=True, bounds=np.log(_BOUNDS)
    )
    return result.x


class SubsetGPR(RegressorMixin, BaseEstimator):
    """GP regression with MATLAB fitrgp's defaults, approximately (§7.4, Q28).

    Squared-exponential isotropic kernel, constant mean (the training mean), Gaussian noise;
    initial sigma_f = sigma_n = std(y)/sqrt(2) and length scale = mean std of the inputs;
    hyper-parameters by maximum marginal likelihood on a random active set of `active_set`
    rows ('sd'), then predictions from all training rows with those hyper-parameters
    ('exact' prediction).
    """

    def __init__(self, active_set: int = 1000, random_state: int | None = None):
        self.active_set = active_set
        self.random_state = random_state

    def fit(self, x, y):
        x, y = np.asarray(x, float), np.asarray(y, float)
        rng = np.random.default_rng(self.random_state)
        self.offset_ = float(y.mean())
        sigma = max(float(y.std()) / np.sqrt(2), 1e-6)
        length = max(float(x.std(axis=0).mean()), 1e-3)
        subset = rng.choice(len(y), min(self.active_set, len(y)), replace=False)
        theta = _max_likelihood(x[subset], y[subset] - self.offset_, (sigma**2, length, sigma**2))
        self.constant_, self.length_, noise = (float(v) for v in np.exp(theta))
        self.kernel_ = Constant(self.constant_, _BOUNDS[0]) * RBF(
            self.length_, _BOUNDS[1]
        ) + WhiteKernel(noise, _BOUNDS[2])
        # The posterior mean is constant * exp(-|x - X|^2 / (2 l^2)) @ alpha + offset (the
        # white-noise term does not covary with new points); kept as arrays so that a
        # prediction is one matrix product.
        k = _se(_sq_dist(x), self.constant_, self.length_)
        k[np.diag_indices_from(k)] += noise + _JITTER
        factor = scipy.linalg.cho_factor(k, lower=True, overwrite_a=True, check_finite=False)
        self.x_train_ = x
        self.alpha_ = scipy.linalg.cho_solve(factor, y - self.offset_, check_finite=False)
        return self

    def __getstate__(self):  # the cached |X|^2 is not saved
        return {k: v for k, v in self.__dict__.items() if k != "_sq"}

    def predict(self, x):
        x = np.atleast_2d(np.asarray(x, float))
        if getattr(self, "_sq", None) is None:  # |X|^2 of the training rows, once per model
            self._sq = np.einsum("ij,ij->i", self.x_train_, self.x_train_)
        if len(x) == 1 and np.isfinite(x).all():  # the planner's call: one row, no temporaries
            d2 = self._sq + x[0] @ x[0]
            d2 -= 2.0 * (self.x_train_ @ x[0])
            k = _se(np.maximum(d2, 0.0, out=d2), self.constant_, self.length_)
            return np.array([k @ self.alpha_ + self.offset_])
        finite = np.isfinite(x).all(axis=1)
        xf = x[finite]
        d2 = np.empty((len(x), len(self._sq)))
        # |x - X|^2 = |x|^2 + |X|^2 - 2 x.X: one matrix product; a row with an infinite or
        # NaN feature (the reference's Q-quirks) is measured directly, as inf - inf would not be
        d2[finite] = np.maximum(
            np.einsum("ij,ij->i", xf, xf)[:, None] + self._sq[None, :] - 2 * xf @ self.x_train_.T,
            0.0,
        )
        d2[~finite] = ((x[~finite, None, :] - self.x_train_[None, :, :]) ** 2).sum(axis=2)
        k = np.exp(-0.5 * d2 / self.length_**2)
        return self.constant_ * k @ self.alpha_ + self.offset_
