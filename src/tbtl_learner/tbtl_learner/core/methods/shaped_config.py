"""The options of Shaped (ours); the defaults are Shaped v2, the method as evaluated.

v2 is the core (the pick, the Tensor stage, the shaped W search) and settle: what the ablation on the tuning seeds
7-11 kept by its rule (results/tuning/shaped_ablation_seeds_7_11/README.md); its evaluation is
results/evaluation/shaped_v2_draw_1223. The other options (guard, race, hedge, focus, share, escape) are off in v2;
the contextual fine-tuning uses focus.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from tbtl_learner.core.methods.algorithm1 import Algorithm1Config
from tbtl_learner.core.methods.interface import MethodConfig


@dataclass(frozen=True)
class ShapedConfig(MethodConfig):
    """Shaped (ours): Tensor-best for a share of the budget, then CMA-ES on the full W from the incumbents."""

    # Shaped v2 left both off (results/evaluation/shaped_v2_draw_1223/protocol.json names them so)
    RETIRED: ClassVar[dict[str, tuple[object, str]]] = {"race_smooth_only": (False, "2c7a1aa"),
                                                        "escape_unrewarded": (0.0, "2c7a1aa")}

    s_init: str = "best"  # best: each target's start from the sources rolled out on it; given: the run's start_weights
    tensor_share: float = 0.25  # share of the budget spent as Tensor-best (Algorithm 1) before the W search
    sigma_w: float = 0.5  # sigma0 of the W searches, in row-scale units
    complement_scale: float = 0.3  # the W search's exploration outside the latent skills' span, relative to inside
    sigma_s: float = 0.5  # the Tensor stage's Algorithm 1 options (as Algorithm1Config)
    sigma_l: float = 0.2
    s_generations: int = 6
    l_generations: int = 3
    guard: bool = False  # the default policy joins the pick; a target it wins is searched from it in W, no transfer
    guard_sigma: float = 0.0  # a target the default won is searched isotropically at this sigma0 (0: shaped, sigma_w)
    pick_race: int = 0  # 0 tries every source on every target; k races them: each on one target, then the k best
    hedge_starts: bool = False  # every second target starts from a random source (Algorithm 1's start), not its pick
    focus_unsolved: bool = False  # in the W phase, the searches of solved tasks pause while another task is unsolved
    focus_from: float = 0.0  # share of the budget used before focus_unsolved applies
    share_solved: bool = False  # a solved task's incumbent is tried once on each unsolved task; a winner restarts it
    escape: str = "off"  # off | unsolved | none_solved: failing tasks' W searches explore isotropically
    escape_sigma: float = 3.0  # that search's sigma0
    settle: float = 0.1  # a task's W search, once its incumbent succeeds, restarts from it at settle * sigma_w (0: off)
    settle_stage: bool = True  # with settle: a task solved in the Tensor stage leaves it for its own W search

    def stage_config(self) -> Algorithm1Config:
        return Algorithm1Config(sigma_s=self.sigma_s, sigma_l=self.sigma_l, s_generations=self.s_generations,
                                l_generations=self.l_generations, s_init="best")

    def validate(self) -> None:
        self.stage_config()  # raises on a bad Algorithm 1 option
        if self.s_init not in ("best", "given"):
            raise ValueError(f"s_init must be best or given for shaped, got {self.s_init!r}")
        if not 0.0 <= self.tensor_share < 1.0:
            raise ValueError(f"tensor_share must be in [0, 1), got {self.tensor_share}")
        if self.s_init == "given" and self.tensor_share > 0:
            raise ValueError("s_init=given starts the W search from given policies; it takes no Tensor stage "
                             f"(tensor_share {self.tensor_share})")
        for name in ("guard", "pick_race", "hedge_starts"):
            if getattr(self, name) and self.s_init != "best":
                raise ValueError(f"{name} is an option of s_init=best's pick, not of s_init={self.s_init}")
        if self.pick_race < 0:
            raise ValueError(f"pick_race is a number of sources >= 0, got {self.pick_race}")
        if self.guard_sigma < 0 or (self.guard_sigma and not self.guard):
            raise ValueError(f"guard_sigma is a sigma0 >= 0 for the guard's targets: set guard (got {self.guard_sigma})")
        self._validate_w_phase()

    def _validate_w_phase(self) -> None:
        if not 0.0 <= self.focus_from < 1.0 or (self.focus_from and not self.focus_unsolved):
            raise ValueError(f"focus_from is a share of the budget in [0, 1) for focus_unsolved, got {self.focus_from} "
                             f"(focus_unsolved {self.focus_unsolved})")
        if self.escape not in ("off", "unsolved", "none_solved"):
            raise ValueError(f"escape must be off, unsolved or none_solved, got {self.escape!r}")
        if self.escape != "off" and self.tensor_share == 0:
            raise ValueError("escape acts at the switch from the Tensor stage to the W search: set tensor_share > 0")
        if not 0.0 <= self.settle <= 1.0:
            raise ValueError(f"settle is a share of sigma_w in [0, 1], got {self.settle}")
        if self.settle_stage and not (self.settle and self.tensor_share > 0):
            raise ValueError("settle_stage settles the Tensor stage's solved tasks: set settle and tensor_share > 0 "
                             f"(got settle {self.settle}, tensor_share {self.tensor_share})")
        for name in ("sigma_w", "complement_scale", "escape_sigma"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
