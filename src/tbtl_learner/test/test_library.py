"""The lifelong latent-skill library (tbtl_learner.core.library): versions, incremental updates, artifacts."""

import numpy as np
import pytest

from tbtl_learner.core.artifacts import load_library, save_library
from tbtl_learner.core.latent_skills import contract
from tbtl_learner.core.library import add_tasks, empty_library
from tbtl_learner.core.methods import new_run
from tbtl_learner.core.policy_classes import POLICY_CLASSES
from tbtl_sim.core.tasks import source_variants, target_variants

RBF_PD = POLICY_CLASSES["rbf_pd"]


def low_rank_policies(count: int, seed: int, ranks=(4, 2, 3)) -> np.ndarray:
    """``count`` policies whose stack (in search units) is exactly a Tucker tensor of ``ranks``."""
    rng = np.random.default_rng(seed)
    d, a = RBF_PD.shape
    core = rng.standard_normal(ranks)
    u1, u2 = np.linalg.qr(rng.standard_normal((d, ranks[0])))[0], np.linalg.qr(rng.standard_normal((a, ranks[1])))[0]
    u3 = rng.standard_normal((count, ranks[2]))
    w = np.einsum("ijk,di,aj,pk->pda", core, u1, u2, u3)
    return w * RBF_PD.row_scales


def test_a_library_grows_by_versions_across_families_and_fits_its_tasks():
    """Two families' tasks, added one family at a time: versions 1 and 2, every task's family and parameters
    kept, and (the policies being exactly of Tucker ranks (4, 2, 3) in search units) a fit to round-off."""
    library = empty_library()
    assert library.version == 0 and library.task_count == 0
    shared = low_rank_policies(12, seed=0)
    reach, bic = source_variants("reach", 6), source_variants("bic", 6)
    library = add_tasks(library, reach, shared[:6], note="reach")
    library = add_tasks(library, bic, shared[6:], note="bic")
    assert library.version == 2 and library.task_count == 12
    assert library.families == ["reach"] * 6 + ["bic"] * 6
    assert library.parameters[7] == list(bic[1].parameters)
    assert [h["version"] for h in library.history] == [1, 2] and library.history[1]["start"] == "previous version"
    assert library.fit_error() < 1e-8
    skills = library.latent_skills()
    for p in (0, 9):  # W_p = L x3 s_p, in W units
        assert np.allclose(contract(skills.latent, skills.source_task_weights[p]), shared[p], atol=1e-8)


def test_the_warm_started_update_reaches_the_factorisation_from_scratch():
    """Adding tasks starts HOOI from the previous version's factors; it ends at the fit HOSVD-initialised HOOI
    reaches on the same tasks (measured on policies that are not exactly low-rank)."""
    rng = np.random.default_rng(3)
    first = low_rank_policies(10, seed=1) + 0.05 * rng.standard_normal((10, *RBF_PD.shape)) * RBF_PD.row_scales
    more = low_rank_policies(5, seed=2) * 0.5
    library = add_tasks(empty_library(), source_variants("throw", 10), first)
    warm = add_tasks(library, source_variants("cast", 5), more)
    cold = add_tasks(library, source_variants("cast", 5), more, from_scratch=True)
    assert warm.history[-1]["start"] == "previous version" and cold.history[-1]["start"] == "hosvd"
    assert warm.ranks == cold.ranks
    assert abs(warm.fit_error() - cold.fit_error()) < 1e-4


def test_an_update_keeps_the_latent_skills_aligned_with_the_previous_version():
    """HOOI returns its own basis (signs, rotations); the update rotates it back towards the last version's
    (orthogonal Procrustes per factor, the core counter-rotated), so the latent skills move far less than
    HOOI's basis would have them, and the tensor is unchanged by it."""
    from tbtl_learner.core.library import _aligned, _hooi

    policies = low_rank_policies(18, seed=4, ranks=(8, 2, 16))
    variants = source_variants("reach", 18)
    library = add_tasks(empty_library(), variants[:17], policies[:17])
    again = add_tasks(library, variants[17:], policies[17:])
    assert again.ranks == library.ranks == [8, 2, 16]
    raw, _ = _hooi(library._search_tensor(policies), tuple(again.ranks), "svd")
    aligned = _aligned(raw, library.factors, 17)
    assert np.allclose(aligned.tensor(), raw.tensor())
    before = library.factors.latent_skills()

    def moved(factors):
        return np.linalg.norm(factors.latent_skills() - before) / np.linalg.norm(before)

    assert moved(again.factors) < 0.5 * moved(raw)  # measured: 0.14 against 0.54
    assert np.allclose(contract(again.latent_skills().latent, again.factors.task_weights()[17]), policies[17],
                       atol=1e-8)


def test_library_round_trip_subsets_and_learners_use_it(tmp_path):
    library = add_tasks(empty_library(), source_variants("reach", 4), low_rank_policies(4, seed=5))
    library = add_tasks(library, source_variants("bic", 3), low_rank_policies(3, seed=6))
    path = save_library(library, tmp_path / "library.npz")
    loaded = load_library(path)
    assert loaded.version == 2 and loaded.families == library.families and loaded.history == library.history
    assert np.allclose(loaded.factors.tensor(), library.factors.tensor())
    assert load_library(tmp_path / "none.npz", missing_ok=True).task_count == 0
    with pytest.raises(ValueError, match="no artifact at"):
        load_library(tmp_path / "none.npz")
    bic_only = loaded.latent_skills(("bic",))
    assert bic_only.source_weights.shape == (3, 28, 2) and bic_only.metadata["families"] == ["bic"]
    with pytest.raises(ValueError, match="holds no task of"):
        loaded.latent_skills(("cast",))
    learner = new_run("tensor", target_variants("throw", 1), loaded.latent_skills(), budget=20, s_init="best")
    assert learner.result().latent.shape == (28, 2, loaded.ranks[2])
    with pytest.raises(ValueError, match="one .* policy per task"):
        add_tasks(loaded, source_variants("cast", 2), low_rank_policies(1, seed=7))
