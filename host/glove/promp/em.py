"""Maximum likelihood / MAP fitting of a ProMP by expectation-maximization.

Model: each demonstration i has weights w_i ~ N(mu, Sigma) and is observed with white noise,
y_i = Phi_i w_i + eps, eps ~ N(0, sigma^2 I). EM alternates the Gaussian posterior of every w_i
(E-step) with closed-form updates of mu, Sigma and sigma^2 (M-step); each iteration cannot lower
the objective, which is the marginal log-likelihood sum_i log N(y_i; Phi_i mu, Phi_i Sigma Phi_i^T
+ sigma^2 I) plus, for MAP, the log of an inverse-Wishart-shaped prior on Sigma,
-(nu0 / 2) (log|Sigma| + s0^2 tr Sigma^-1), which acts like nu0 extra demonstrations whose weights
scatter by s0 around the mean (it keeps Sigma full rank with few demonstrations).

Everything runs on per-demonstration sufficient statistics (A^T A, A^T Y, sum y^2), never on the
samples, and demonstrations of the same length share their posterior covariance, so an iteration
costs a few (D K)^3 products per distinct length, whatever the number of samples.

Sigma is used through a factor L (Sigma = L L^T, L possibly rank-deficient), so the E-step never
inverts Sigma: w = mu + L v with v ~ N(0, I), and the posterior of v has precision
C = I + L^T G L / sigma^2 (G = I_D (x) A^T A).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import linalg


@dataclass
class DemoGroup:
    """Sufficient statistics of demonstrations sharing one phase grid.

    gram: A^T A (K, K); rhs: A^T Y per demonstration, flattened joint-major (n_g, D K);
    sq: sum of y^2 per demonstration (n_g,); n_samples: samples per demonstration (per joint).
    """

    gram: np.ndarray
    rhs: np.ndarray
    sq: np.ndarray
    n_samples: int


@dataclass
class EMResult:
    mean: np.ndarray
    cov: np.ndarray
    noise_var: float
    objective: list[float] = field(default_factory=list)  # before each iteration, then the final one
    converged: bool = False


def factor(cov: np.ndarray) -> np.ndarray:
    """A square factor L with L L^T = cov: Cholesky if cov is positive definite, else from eigh."""
    try:
        return np.linalg.cholesky(cov)
    except np.linalg.LinAlgError:
        vals, vecs = np.linalg.eigh(cov)
        return vecs * np.sqrt(np.clip(vals, 0.0, None))[None, :]


def _block_apply(gram: np.ndarray, x: np.ndarray, n_joints: int) -> np.ndarray:
    """(I_D (x) gram) @ x for x of shape (D K, m) without forming the Kronecker product."""
    k = gram.shape[0]
    return np.matmul(gram, x.reshape(n_joints, k, -1)).reshape(n_joints * k, -1)


def _group_terms(group: DemoGroup, mean: np.ndarray, lfac: np.ndarray, noise: float, n_joints: int):
    """Posterior and likelihood terms of one group: means m_i, L V L^T, tr(V), per-demo log-lik."""
    gl = _block_apply(group.gram, lfac, n_joints)  # G L
    ltgl = lfac.T @ gl
    c = ltgl / noise
    c[np.diag_indices_from(c)] += 1.0
    chol = linalg.cho_factor(c, lower=True, check_finite=False)
    v = linalg.cho_solve(chol, np.eye(c.shape[0]), check_finite=False)
    v = 0.5 * (v + v.T)
    logdet_c = 2.0 * np.sum(np.log(np.diag(chol[0])))
    gmean = _block_apply(group.gram, mean[:, None], n_joints)[:, 0]  # G mu
    u = (group.rhs - gmean[None, :]) @ lfac / noise  # (n_g, r)
    vu = u @ v
    post_mean = mean[None, :] + vu @ lfac.T
    rr = group.sq - 2.0 * group.rhs @ mean + mean @ gmean  # ||y - Phi mu||^2
    n = group.n_samples * n_joints
    loglik = -0.5 * (n * np.log(2.0 * np.pi * noise) + logdet_c + rr / noise - np.sum(u * vu, axis=1))
    return post_mean, lfac @ v @ lfac.T, float(np.trace(v)), loglik


def log_likelihood(groups: list[DemoGroup], mean: np.ndarray, cov: np.ndarray, noise: float,
                   n_joints: int) -> np.ndarray:
    """Marginal log-likelihood of every demonstration, in group order."""
    lfac = factor(cov)
    return np.concatenate([_group_terms(g, mean, lfac, noise, n_joints)[3] for g in groups])


def _log_prior(lfac: np.ndarray, prior_var: float, strength: float) -> float:
    if strength == 0.0:
        return 0.0
    diag = np.diag(lfac)
    if np.any(np.triu(lfac, 1)) or np.any(diag <= 0):  # eigh factor: Sigma not positive definite
        return -np.inf
    inv = linalg.solve_triangular(lfac, np.eye(lfac.shape[0]), lower=True, check_finite=False)
    return -0.5 * strength * (2.0 * np.sum(np.log(diag)) + prior_var * np.sum(inv * inv))


def fit(groups: list[DemoGroup], mean: np.ndarray, cov: np.ndarray, noise: float, n_joints: int, *,
        prior_var: float, prior_strength: float, noise_floor: float, max_iter: int = 100,
        tol: float = 1e-9) -> EMResult:
    """Run EM from (mean, cov, noise) until the objective's relative gain is below tol."""
    n_demos = sum(len(g.sq) for g in groups)
    n_total = sum(len(g.sq) * g.n_samples for g in groups) * n_joints
    dk = mean.size
    result = EMResult(mean, cov, noise)
    previous = -np.inf
    for _ in range(max_iter + 1):
        lfac = factor(cov)
        terms = [_group_terms(g, mean, lfac, noise, n_joints) for g in groups]
        objective = float(sum(t[3].sum() for t in terms)) + _log_prior(lfac, prior_var, prior_strength)
        result.objective.append(objective)
        result.mean, result.cov, result.noise_var = mean, cov, noise
        if objective - previous <= tol * abs(objective):
            result.converged = True
            break
        if len(result.objective) > max_iter:
            break
        previous = objective
        # M-step.
        post_means = np.concatenate([t[0] for t in terms])
        new_mean = post_means.mean(axis=0)
        centered = post_means - new_mean
        scatter = centered.T @ centered
        for g, t in zip(groups, terms):
            scatter += len(g.sq) * t[1]
        scatter[np.diag_indices(dk)] += prior_strength * prior_var
        new_cov = scatter / (n_demos + prior_strength)
        new_cov = 0.5 * (new_cov + new_cov.T)
        sse = 0.0
        for g, t in zip(groups, terms):
            m = t[0]
            gm = _block_apply(g.gram, m.T, n_joints).T  # G m_i, (n_g, DK)
            rank = lfac.shape[1]
            sse += float(np.sum(g.sq - 2.0 * np.sum(g.rhs * m, axis=1) + np.sum(m * gm, axis=1)))
            sse += len(g.sq) * noise * (rank - t[2])  # tr(G P) = sigma^2 (r - tr V)
        mean, cov, noise = new_mean, new_cov, max(sse / n_total, noise_floor)
    return result
