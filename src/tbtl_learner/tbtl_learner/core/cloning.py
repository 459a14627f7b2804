"""Source policies for the competitor classes (paper Sec. 4.3) by behavioural cloning.

The competitors need their own source policies for their matrix transfer. They are fitted to the
same behaviour as the RBF+PD sources: each RBF+PD source policy is rolled out on its source task
and the competitor is fitted to the recorded (state, time) -> executed action pairs. ELLA and
RBF-ELLA are linear in their parameters: ridge least squares, regularised towards the class's
default policy in search units. The FCNN is fitted by pycma on the same squared error. Pure core.
"""

from __future__ import annotations

import cma
import numpy as np

from tbtl_learner.core.policy_classes import (
    FcnnPolicy,
    PolicyClass,
    ella_features,
    normalised_inputs,
    policy_class,
    rbf_tiling_features,
)
from tbtl_learner.core.rollout import InProcessRollout
from tbtl_sim.core.tasks import TaskVariant

RIDGE = 1e-3  # weight of |(W - W_default) / row_scales|^2 per sample


def demonstration_data(rollout: InProcessRollout, variant: TaskVariant, weights: np.ndarray):
    """(positions, velocities, times, actions) at every tick of the RBF+PD policy's episode."""
    trajectory = rollout(variant, weights).trajectory
    n = len(trajectory.actions)
    return trajectory.ee_position[:n], trajectory.ee_velocity[:n], trajectory.times[:n], trajectory.actions


def _fit_linear(pc: PolicyClass, features, positions, velocities, times, actions) -> np.ndarray:
    phi = np.array([features(p, v, t) for p, v, t in zip(positions, velocities, times)])  # n x D
    scales = pc.row_scales  # (D, 1): W = W0 + scales * X
    design = phi * scales.T
    residual = actions - phi @ pc.default
    lam = RIDGE * len(phi)
    x = np.linalg.solve(design.T @ design + lam * np.eye(pc.rows), design.T @ residual)
    return pc.default + scales * x


def _fit_fcnn(pc: PolicyClass, positions, velocities, times, actions, seed: int, evaluations: int) -> np.ndarray:
    inputs = normalised_inputs(positions, velocities, times)
    spread = float(np.std(actions)) or 1.0

    def loss(x: np.ndarray) -> float:
        w = pc.default + pc.row_scales * np.asarray(x).reshape(2, pc.rows).T
        error = FcnnPolicy(w).forward(inputs) - actions
        return float(np.mean(error**2)) / spread**2 + RIDGE * float(np.sum(np.asarray(x) ** 2))

    es = cma.CMAEvolutionStrategy(np.zeros(2 * pc.rows), 0.3, {"seed": seed + 1, "verbose": -9, "maxfevals": evaluations})
    es.optimize(loss)
    return pc.default + pc.row_scales * np.asarray(es.result.xbest).reshape(2, pc.rows).T


def clone_policy(class_name: str, rollout: InProcessRollout, variant: TaskVariant, rbf_pd_weights: np.ndarray,
                 seed: int = 0, fcnn_evaluations: int = 6000) -> np.ndarray:
    """A ``class_name`` policy (D x 2) fitted to what the RBF+PD policy does on ``variant``."""
    pc = policy_class(class_name)
    data = demonstration_data(rollout, variant, rbf_pd_weights)
    if class_name == "ella":
        return _fit_linear(pc, ella_features, *data)
    if class_name == "rbf_ella":
        return _fit_linear(pc, rbf_tiling_features, *data)
    if class_name == "fcnn":
        return _fit_fcnn(pc, *data, seed=seed, evaluations=fcnn_evaluations)
    raise ValueError(f"cloning into {class_name!r} is not defined (ella, rbf_ella, fcnn)")
