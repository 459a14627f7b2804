"""The paper's experiments (Secs. 4.2-4.4) at a full and a ``--quick`` scale, with a command line.

    python -m tbtl_learner.study transfer   [--quick]  # Sec. 4.2 + 4.3: 16 pairs, every method
    python -m tbtl_learner.study curriculum [--quick]  # Sec. 4.4: Reach -> Throw -> BIC vs none (--transfer-method shaped: ours)
    python -m tbtl_learner.study sweep      [--quick]  # the paper's methods on 4 pairs at other budgets
    python -m tbtl_learner.study catch      [--quick]  # Tensor-keep (ours) on the BIC and casting targets
    python -m tbtl_learner.study arm        [--quick]  # the learned policies on a 7-joint arm, then fine-tuned there
    python -m tbtl_learner.study contextual [--quick]  # contextual task weights: zero-shot on unseen variants, fine-tuned
    python -m tbtl_learner.study library    [--quick]  # the lifelong skill library: leave one family out
    python -m tbtl_learner.study validate   [--out D]  # a sample of the policies over ROS
    python -m tbtl_learner.study evaluate   --protocol D  # a frozen evaluation: D/protocol.json's runs, D/EVALUATION.md
    python -m tbtl_learner.study report     [--out D]  # results/REPORT.md and the pictures
    python -m tbtl_learner.study all        [--quick]  # all of the above

Transfer: every family as source and as target (16 pairs). Methods: Scratch, Direct, Matrix and
Tensor on the RBF+PD network (Sec. 4.2); ours, Tensor-best (s initialised from each target's best
source) and Tensor-wide (the L phases explore at sigma_l 0.5 instead of 0.2); the competitors
ELLA, RBF-ELLA and FCNN, each with its matrix transfer (Sec. 4.3).
Sources: the 16 source variants of the source family; RBF+PD sources are imitation fits of
computed demonstrations refined by constructive MTL (Sec. 3.3) and factorised with the rank
rule's ranks; competitor sources are behavioural clones of the imitation fits
(``tbtl_learner.core.cloning``), refined by RL in their own class until their success on their own
tasks is within 10 points of RBF+PD's or a cap per source is hit; all are cached under ``out/sources``. Seed s learns the target
variants ``s*T .. s*T+T-1`` of the family's 50, so seeds also sample different targets; seeds 0
and 1 tuned the methods and are held out of the full scale (seeds 2-6). Every method spends
exactly the same rollout budget on the same targets with the same seeds. Scratch does not depend
on the source, so it is run once per target family and seed. Each study keeps a journal of its
finished runs and resumes from it when restarted with the same arguments.

Results are JSON (every run, with learning curves) and CSV (one row per pair and method) under
``--out`` (default ``results/study``; ``out/study-quick`` with ``--quick``).
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import threading
from pathlib import Path

from tbtl_learner.core.evaluation import DEFAULT_ENGINE, ENGINES
from tbtl_learner.core.evaluators import make_evaluator
from tbtl_learner.study.arm import ARM, arm_study
from tbtl_learner.study.contextual import contextual_study
from tbtl_learner.study.curriculum import curriculum_file, curriculum_study
from tbtl_learner.study.evaluation import evaluate
from tbtl_learner.study.library import library_study
from tbtl_learner.study.report import KEEP_IN_FOLDER, write_report
from tbtl_learner.study.schema import FULL, METHODS, QUICK, TRANSFER_METHODS, Scale
from tbtl_learner.study.sweep import budget_sweep
from tbtl_learner.study.transfer import transfer_study
from tbtl_sim.core.families import FAMILIES


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    _add_commands(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    if args.command == "evaluate":
        return _evaluate(args)
    quick = getattr(args, "quick", False)
    out = Path(args.out or ("out/study-quick" if quick else "results/study"))
    if args.command == "report":
        print(f"wrote {write_report(out)}")
        return 0
    if args.command == "validate":
        from tbtl_learner.study.validation import validate_over_ros  # the only part that needs rclpy

        validate_over_ros(out)
        return 0
    with _sigterm_as_ctrl_c() as received:
        try:
            return _run(args, out, quick)
        except KeyboardInterrupt:
            signum = received[0] if received else signal.SIGINT
            print(f"study: stopped by {signal.Signals(signum).name}; the runs that finished are kept in {out}, and "
                  "the same command resumes from them", file=sys.stderr)
            return 128 + signum


def _add_commands(sub) -> None:
    """One subparser per command, with the options each takes."""
    commands = {
        "transfer": "Sec. 4.2 + 4.3: the 16 source/target pairs with every method",
        "curriculum": "Sec. 4.4: Reach -> Throw -> BIC against no curriculum",
        "sweep": "the paper's methods on Reach->BIC, Throw->BIC, Throw->Cast, Reach->Throw at other budgets",
        "catch": "Tensor-keep (ours: the ball must stay in the cup) on every source -> BIC and -> casting pair",
        "arm": "the learned policies of every family on the 7-joint KUKA LBR iiwa arm, then fine-tuned on it",
        "contextual": "contextual task weights W(c): zero-shot on 20 held-out variants per family, then fine-tuned",
        "library": "the lifelong latent-skill library over all four families; transfer to each from the other three",
        "validate": "re-run a sample of the learned policies over ROS (starts a sim and a policy node)",
        "evaluate": "run a frozen evaluation's protocol (resuming its journal) and write its EVALUATION.md",
        "report": "write REPORT.md and the pictures from the JSON results",
        "all": "transfer, curriculum, sweep, catch, arm, contextual, library, validate, report",
    }
    for name, text in commands.items():
        p = sub.add_parser(name, help=text)
        if name == "evaluate":
            p.add_argument("--protocol", required=True, help="the evaluation's folder (its protocol.json)")
            p.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
            p.add_argument("--cache", default="out/sources", help="folder of cached source policies (default out/sources)")
            continue
        p.add_argument("--out", default=None, help="results folder (default results/study, or out/study-quick)")
        if name not in ("report", "validate"):
            p.add_argument("--quick", action="store_true", help="the minutes-long smoke scale")
            p.add_argument("--workers", type=int, default=None, help="worker processes or actors (default: one per core)")
            p.add_argument("--evaluator", choices=["pool", "ray", "inprocess"], default="pool",
                           help="pool: processes on this machine (default); ray: Ray actors; inprocess: one process")
            p.add_argument("--ray-address", default=None, help="a running Ray cluster (default: start Ray locally)")
            p.add_argument("--engine", choices=list(ENGINES), default=DEFAULT_ENGINE,
                           help="rollout engine: sequential (default: the reference, and the faster engine in "
                                "the study-scale runs timed) or batched (many episodes per pybullet world)")
            p.add_argument("--seeds", type=int, nargs="+", default=None, help="override the scale's seeds")
            p.add_argument("--budget", type=int, default=None, help="override the rollouts per run")
            p.add_argument("--sweep-budgets", type=int, nargs="+", default=None,
                           help="override the budget sweep's budgets")
            p.add_argument("--families", nargs="+", choices=FAMILIES, default=list(FAMILIES))
            p.add_argument("--targets", nargs="+", choices=FAMILIES, default=None,
                           help="transfer: only these target families (every source of --families)")
            p.add_argument("--methods", nargs="+", choices=list(METHODS), default=list(TRANSFER_METHODS))
            p.add_argument("--cache", default="out/sources", help="folder of cached source policies (default out/sources)")
            p.add_argument("--transfer-method", choices=["tensor", "shaped"], default=None,
                           help="curriculum: how each stage transfers to the next (default tensor, the paper's; "
                                "all runs both)")


def _evaluate(args: argparse.Namespace) -> int:
    """``evaluate``: a frozen evaluation's protocol to its end; a stop keeps the finished runs (exit 130)."""
    with _sigterm_as_ctrl_c():
        try:
            print(f"wrote {evaluate(Path(args.protocol), args.workers, Path(args.cache))}")
        except KeyboardInterrupt:
            print(f"evaluate: stopped; the finished runs are kept in {args.protocol}, and the same command resumes "
                  "from them", file=sys.stderr)
            return 130
    return 0


@contextlib.contextmanager
def _sigterm_as_ctrl_c():
    """SIGTERM (``kill``, ``timeout``, a job scheduler) stops a study as Ctrl-C does, by KeyboardInterrupt: the
    evaluator is closed (the pool's workers stopped: at once in whole runs, after their chunk of a generation's
    rollouts otherwise) and the journals keep the finished runs. Yields the signals received; restores the previous
    handler (``main`` also runs inside other programs, such as the tests)."""
    received: list[int] = []

    def interrupt(signum, _frame) -> None:
        received.append(signum)
        raise KeyboardInterrupt

    installed = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, interrupt) if installed else None
    try:
        yield received
    finally:
        if installed:
            signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)


def _run(args: argparse.Namespace, out: Path, quick: bool) -> int:
    """The study ``args.command`` asks for (every command but report and validate), into ``out``."""
    scale = QUICK if quick else FULL
    if args.seeds:
        scale = Scale(**{**scale.__dict__, "name": "custom", "seeds": tuple(args.seeds),
                         "curriculum_seeds": tuple(args.seeds), "sweep_seeds": tuple(args.seeds)})
    if args.budget:
        scale = Scale(**{**scale.__dict__, "name": "custom", "budget": args.budget})
    if args.sweep_budgets:
        scale = Scale(**{**scale.__dict__, "sweep_budgets": tuple(args.sweep_budgets)})
    options = {"address": args.ray_address, "engine": args.engine} if args.evaluator == "ray" else {"engine": args.engine}
    evaluator = make_evaluator(args.evaluator, args.workers, **options)
    try:
        if args.command in ("transfer", "all"):
            pairs = None if not args.targets else [(s, t) for s in args.families for t in args.families
                                                   if t in args.targets]
            study = transfer_study(scale, evaluator, out, tuple(args.families), tuple(args.methods), args.cache,
                                   pairs=pairs)
            print(f"transfer study: {len(study['runs'])} runs in {study['wall_s'] / 60:.1f} min; "
                  f"wrote {out / 'transfer.json'} and {out / 'transfer.csv'}")
        if args.command in ("curriculum", "all"):
            for method in [args.transfer_method] if args.transfer_method else (
                    ["tensor"] if args.command == "curriculum" else ["tensor", "shaped"]):
                study = curriculum_study(scale, evaluator, out, transfer_method=method)
                print(f"curriculum study ({method}): {len(study['runs'])} seeds in {study['wall_s'] / 60:.1f} min; "
                      f"wrote {out / curriculum_file(method)}")
        if args.command in ("catch", "all"):
            catch = [(s, t) for s in args.families for t in args.families if t in ("bic", "cast")]
            study = transfer_study(scale, evaluator, out / KEEP_IN_FOLDER, tuple(args.families), ("tensor_keep",),
                                   args.cache, pairs=catch)
            print(f"keep-in study: {len(study['runs'])} runs; wrote {out / KEEP_IN_FOLDER / 'transfer.json'}")
        if args.command in ("arm", "all"):
            arm_evaluator = make_evaluator(args.evaluator, args.workers, **{**options, "config": ARM})
            try:
                study = arm_study(scale, evaluator, arm_evaluator, out, args.cache,
                                  fine_tune_budget=40 if quick else 2000)
            finally:
                arm_evaluator.close()
            print(f"arm study in {study['wall_s'] / 60:.1f} min; wrote {out / 'arm.json'}")
        if args.command in ("contextual", "all"):
            study = contextual_study(scale, evaluator, out, args.cache)
            print(f"contextual study in {study['wall_s'] / 60:.1f} min; wrote {out / 'contextual.json'}")
        if args.command in ("library", "all"):
            study = library_study(scale, evaluator, out, args.cache)
            print(f"library study: {len(study['runs'])} runs in {study['wall_s'] / 60:.1f} min; wrote "
                  f"{out / 'library.json'} and {out / 'library.npz'}")
        if args.command in ("sweep", "all"):
            studies = budget_sweep(scale, evaluator, out, cache=args.cache)
            print(f"budget sweep: {sum(len(s['runs']) for s in studies)} runs at budgets {list(scale.sweep_budgets)}; "
                  f"wrote {out / 'sweep'}")
    finally:
        evaluator.close()
    if args.command == "all":
        from tbtl_learner.study.validation import validate_over_ros  # rclpy only when it is run

        validate_over_ros(out, sample=2 if quick else 8)
        print(f"wrote {write_report(out)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
