"""Search spaces the methods share: seeded CMA-ES, W in search units, per-task W searches, the exploration shape.

Search spaces are scaled so that one sigma fits all parameters: W is searched as ``W0 + row_scales * x``
(RBF+PD: Theta in units of 0.1 m, kp of 100, kd of 10), x laid out actuator-major.
"""

from __future__ import annotations

import cma
import numpy as np

from tbtl_learner.core.methods.interface import Candidate, Rollout
from tbtl_learner.core.policy_classes import PolicyClass


class GaussianSampler:
    """``randn(*shape)`` for pycma from a seeded ``numpy.random.Generator`` (picklable)."""

    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def __call__(self, *shape: int) -> np.ndarray:
        return self.rng.standard_normal(shape)


class SearchFactory:
    """Every CMA-ES of a run: the n-th one made is seeded ``seed * 10007 + n`` and samples from a generator of its
    own, which pickles with it, so a checkpoint holds the whole random state (pycma's default draws from numpy's
    global generator, which does not)."""

    def __init__(self, seed: int) -> None:
        self.seed, self.count = seed, 0

    def new(self, x0: np.ndarray, sigma0: float, diagonal: bool = False) -> cma.CMAEvolutionStrategy:
        self.count += 1
        seed = int(self.seed * 10_007 + self.count)
        options = {"seed": seed, "verbose": -9, "randn": GaussianSampler(seed)}
        if diagonal:
            options["CMA_diagonal"] = True
        return cma.CMAEvolutionStrategy(np.asarray(x0, dtype=float), sigma0, options)


def to_search(policy: PolicyClass, w: np.ndarray) -> np.ndarray:
    """W (D x A) as a point of the W search space (actuator-major, in row-scale units from the default)."""
    return ((np.asarray(w) - policy.default) / policy.row_scales).T.ravel()


def from_search(policy: PolicyClass, z: np.ndarray) -> np.ndarray:
    return policy.default + policy.row_scales * np.asarray(z).reshape(2, policy.rows).T


def exploration_shape(policy: PolicyClass, latent: np.ndarray, complement_scale: float) -> np.ndarray:
    """The map B of a search point y to a W step in search units, x = B y, so that CMA-ES's initial covariance
    sigma^2 B^2 explores the span of the latent skills (in search units) at full scale and its complement at
    ``complement_scale``: it favours the latent skills without being confined to them."""
    latent = np.asarray(latent) / policy.row_scales[:, :, None]  # D x A x K, search units
    skills = np.stack([latent[:, :, k].T.ravel() for k in range(latent.shape[2])], axis=1)  # (A D) x K
    u, singular, _ = np.linalg.svd(skills, full_matrices=False)
    span = u[:, singular > 1e-9 * singular.max()]
    inside = span @ span.T
    return inside + complement_scale * (np.eye(len(inside)) - inside)


class Asked:
    """One generation's search points, search by search (a search's index is the first of its points' keys); told
    each point's fitness: its offset plus the fitness of every rollout it stands for, in the order they ran."""

    def __init__(self) -> None:
        self.searches: list[cma.CMAEvolutionStrategy] = []
        self.points: list[list[np.ndarray]] = []
        self.offsets: dict[tuple[int, int], float] = {}

    def add(self, es: cma.CMAEvolutionStrategy, points: list[np.ndarray]) -> int:
        self.searches.append(es)
        self.points.append([np.asarray(x) for x in points])
        return len(self.searches) - 1

    def tell(self, rollouts: list[Rollout]) -> None:
        fitness = [np.zeros(len(p)) for p in self.points]
        for (e, c), offset in self.offsets.items():
            fitness[e][c] += offset
        for r in rollouts:
            if r.candidate.point is not None:
                e, c = r.candidate.point
                fitness[e][c] += r.fitness
        for es, points, f in zip(self.searches, self.points, fitness):
            if points:
                es.tell(points, f.tolist())


class WSearches:
    """Per-task CMA-ES on the full W: task t's point x is the W step ``row_scales * (B_t x)`` from ``reference[t]``,
    B_t the exploration shape its search was started with (none: isotropic)."""

    def __init__(self, factory: SearchFactory, policy: PolicyClass, reference: list[np.ndarray]) -> None:
        self.factory, self.policy = factory, policy
        self.reference = list(reference)
        self.es: dict[int, cma.CMAEvolutionStrategy] = {}
        self.shapes: dict[int, np.ndarray | None] = {}

    def start(self, t: int, sigma0: float, shape: np.ndarray | None = None) -> None:
        """A new search for task t around its reference, at sigma0."""
        self.es[t] = self.factory.new(np.zeros(self.policy.rows * 2), sigma0)
        self.shapes[t] = shape

    def candidate(self, t: int, x: np.ndarray) -> np.ndarray:
        """Task t's W for a point x of its search."""
        if self.shapes[t] is not None:
            x = self.shapes[t] @ x
        return self.reference[t] + self.policy.row_scales * x.reshape(2, self.policy.rows).T

    def ask(self, asked: Asked, tasks, active=None) -> list[Candidate]:
        """A generation of each task's search in ``tasks`` (only those in ``active`` sample; the others keep their
        place in ``asked``)."""
        candidates = []
        for t in tasks:
            points = self.es[t].ask() if active is None or t in active else []
            e = asked.add(self.es[t], points)
            candidates += [Candidate(t, self.candidate(t, x), (e, c)) for c, x in enumerate(asked.points[e])]
        return candidates
