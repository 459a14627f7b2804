"""Reliability: a generated campaign of bad inputs on every interface, and faults mid-episode and
mid-learning. Every bad input must get a clear error, every node must keep serving, and nothing
unvalidated may reach the simulated arm."""

from __future__ import annotations

import math
import signal
import threading
import time

import numpy as np
import pytest
import rclpy
from action_msgs.msg import GoalStatus
from geometry_msgs.msg import AccelStamped
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.action import ActionServer
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from ros_support import command, new_domain_id, node_process, start_policy, start_sim, wait_until

from tbtl_learner.core.demonstrations import imitation_policy
from tbtl_learner.core.evaluation import InProcessEvaluator, RolloutJob
from tbtl_learner.core.methods import LearningRun, new_run
from tbtl_learner.ros.commander import EpisodeCommander, GoalSender, NoAnswer, call_service, init_context
from tbtl_learner.ros.ros_evaluator import RosEvaluator
from tbtl_msgs.action import Learn, RunEpisode
from tbtl_msgs.msg import ArmState, LearningProgress, PolicyWeights, TaskSpec
from tbtl_msgs.msg import EpisodeResult as EpisodeResultMsg
from tbtl_msgs.srv import LoadLatentSkills, ResetTask, SetPolicy
from tbtl_policy.core.network import weights_to_message_fields
from tbtl_sim.core.families import FAMILY_REGISTRY
from tbtl_sim.core.physics import ArmWorld
from tbtl_sim.core.tasks import TaskVariant, target_variants

pytestmark = pytest.mark.ros

RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
DT = 1.0 / 120.0


class Client:
    """A test-side node with an executor thread, and blocking calls with a deadline."""

    def __init__(self, domain: int) -> None:
        self.context = init_context(domain)
        self.node = rclpy.create_node("reliability_client", context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def call(self, client, request, timeout: float = 10.0):
        return call_service(client, request, timeout)

    def goal(self, sender: GoalSender, goal, timeout: float = 60.0):
        """(accepted, result or None)."""
        handle = sender.send(goal, timeout=10.0)
        if not handle.accepted:
            return False, None
        result = handle.get_result_async()
        wait_until(result.done, timeout, "a goal result")
        return True, result.result()

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def good_policy_fields(seed: int = 0) -> dict:
    w = np.zeros((28, 2))
    w[:26] = np.random.default_rng(seed).normal(0.0, 0.05, (26, 2))
    w[26], w[27] = 400.0, 40.0
    return weights_to_message_fields(w, DT)


def bad_policy_messages(rng: np.random.Generator) -> list[PolicyWeights]:
    good = good_policy_fields()
    out = []
    for field, size in (("theta", 52), ("psi", 4)):
        for bad in (math.nan, math.inf, -math.inf):
            for _ in range(80 if field == "theta" else 20):
                values = list(good[field])
                values[int(rng.integers(size))] = bad
                out.append({**good, field: values})
        for n in (0, 1, size - 1, size + 1, 2 * size, 1000, 100_000):
            out.append({**good, field: [0.5] * n})
    out += [{**good, "basis_count": n} for n in (0, 25, 27, 10_001, 2**31)]
    out += [{**good, "actuator_count": n} for n in (0, 1, 3, 100)]
    out += [{**good, "basis_width": v} for v in (0.0, -1.0, math.nan, math.inf, -math.inf)]
    out += [{**good, "basis_first_centre": v} for v in (math.nan, math.inf, 6.0)]
    out += [{**good, "basis_last_centre": v} for v in (math.nan, -math.inf, -1.0)]
    out += [{**good, "control_period": v} for v in (0.0, -1.0, math.nan, math.inf, 0.01, 1e-9, 1.0)]
    return [PolicyWeights(**fields) for fields in out]


def bad_task_specs(rng: np.random.Generator) -> list[TaskSpec]:
    out = []
    for family in ("", "REACH", "bic ", "juggle", "reach;rm -rf", "x" * 10_000, "ball-in-cup", "Throw", "cst"):
        out.append(TaskSpec(family=family, parameter_names=["target_x", "target_z"], parameter_values=[0.1, 0.1]))
    for name, spec in FAMILY_REGISTRY.items():
        names = list(spec.parameter_names)
        mid = [(lo + hi) / 2 for lo, hi in spec.parameter_ranges]
        for i, (lo, hi) in enumerate(spec.parameter_ranges):
            for _ in range(20):
                values = list(mid)
                values[i] = float(rng.choice([lo - rng.uniform(1e-6, 10), hi + rng.uniform(1e-6, 10)]))
                out.append(TaskSpec(family=name, parameter_names=names, parameter_values=values))
            for bad in (math.nan, math.inf, -math.inf, 1e308, -1e308):
                values = list(mid)
                values[i] = bad
                out.append(TaskSpec(family=name, parameter_names=names, parameter_values=values))
        out.append(TaskSpec(family=name, parameter_names=[], parameter_values=[]))
        out.append(TaskSpec(family=name, parameter_names=names[:1], parameter_values=mid[:1]))
        out.append(TaskSpec(family=name, parameter_names=names + ["extra"], parameter_values=mid + [0.0]))
        out.append(TaskSpec(family=name, parameter_names=[names[0], names[0]], parameter_values=mid))
        out.append(TaskSpec(family=name, parameter_names=names, parameter_values=mid[:1]))
        out.append(TaskSpec(family=name, parameter_names=["mass", "length"], parameter_values=mid))
        out.append(TaskSpec(family=name, parameter_names=names, parameter_values=[0.0] * 100_000))
    return out


def bad_parameters() -> list[tuple[str, Parameter]]:
    """(node, parameter) pairs that must be rejected: wrong types, out of range, read-only."""

    def p(name, kind, **value) -> Parameter:
        return Parameter(name=name, value=ParameterValue(type=kind, **value))

    string, double, integer, boolean = (ParameterType.PARAMETER_STRING, ParameterType.PARAMETER_DOUBLE,
                                        ParameterType.PARAMETER_INTEGER, ParameterType.PARAMETER_BOOL)
    out = []
    for name in ("watchdog_timeout",):
        out += [("sim_node", p(name, string, string_value="fast")), ("sim_node", p(name, boolean, bool_value=True)),
                ("sim_node", p(name, integer, integer_value=1))]
        out += [("sim_node", p(name, double, double_value=v)) for v in (0.0, -1.0, 1e9, math.nan, math.inf)]
    for name in ("max_consecutive_timeouts", "feedback_every"):
        out += [("sim_node", p(name, integer, integer_value=v)) for v in (0, -1, -(2**40))]
        out += [("sim_node", p(name, string, string_value="3")), ("sim_node", p(name, double, double_value=3.0))]
    out += [("sim_node", p("marker_every", integer, integer_value=-5))]
    for name in ("physics_rate", "control_rate", "max_acceleration", "max_speed", "string_stiffness",
                 "string_damping", "episode_duration", "idle_rate"):
        out += [("sim_node", p(name, double, double_value=v)) for v in (100.0, -1.0, math.nan)]
        out += [("sim_node", p(name, string, string_value="1"))]
    for name in ("family", "mode"):
        out += [("sim_node", p(name, string, string_value=v)) for v in ("bic", "realtime", "")]
    for name in ("control_rate", "max_acceleration"):
        out += [("policy_node", p(name, double, double_value=v)) for v in (100.0, -1.0, math.inf)]
        out += [("policy_node", p(name, string, string_value="x"))]
    out += [("policy_node", p("weights_file", string, string_value="/etc/passwd"))]
    out += [("learner_node", p(n, string, string_value="x")) for n in ("family", "runs_dir", "record_best")]
    out += [("learner_node", p("episodes_on_start", integer, integer_value=v)) for v in (5, -1)]
    return out


def write_bad_artifacts(folder) -> list[str]:
    paths = []

    def add(name: str, data: bytes | None = None, arrays: dict | None = None) -> None:
        path = folder / name
        if arrays is not None:
            np.savez(path, **arrays)
        else:
            path.write_bytes(data)
        paths.append(str(path))

    rng = np.random.default_rng(0)
    for i in range(20):
        add(f"random{i}.npz", rng.bytes(int(rng.integers(1, 5000))))
    add("empty.npz", b"")
    add("no_metadata.npz", arrays={"latent": np.zeros((28, 2, 8))})
    add("bad_json.npz", arrays={"metadata": np.array("{not json"), "latent": np.zeros((28, 2, 8))})
    add("wrong_kind.npz", arrays={"metadata": np.array('{"kind": "policies"}'), "weights": np.zeros((1, 28, 2))})
    add("missing_arrays.npz", arrays={"metadata": np.array('{"kind": "latent_skills"}')})
    base = {"metadata": np.array('{"kind": "latent_skills"}'), "latent": np.zeros((28, 2, 8)),
            "source_task_weights": np.zeros((4, 8)), "source_weights": np.zeros((4, 28, 2))}
    add("nan.npz", arrays={**base, "latent": np.full((28, 2, 8), np.nan)})
    add("shape.npz", arrays={**base, "latent": np.zeros((28, 3, 8))})
    add("shape2.npz", arrays={**base, "source_task_weights": np.zeros((5, 8))})
    add("rank1.npz", arrays={**base, "latent": np.zeros(5)})
    paths += [str(folder / "missing.npz"), str(folder), "", "/dev/null", "relative/none.npz"]
    return paths


@pytest.fixture(scope="module")
def system(tmp_path_factory):
    domain = new_domain_id()
    logs = tmp_path_factory.mktemp("reliability")
    sim = start_sim(domain, logs, "watchdog_timeout:=0.3")
    policy = start_policy(domain, logs)
    learner = node_process([*command("learner_node", "tbtl_learner.ros.learner_node"), "--ros-args",
                           "-p", f"runs_dir:={logs / 'runs'}"], domain, logs, "learner_node")
    # A second sim without a policy, driven by the test with bad commands: lockstep (each tick waits for the
    # command stamped with it, so the counts are exact) on a clock of its own.
    bare_sim = node_process([*command("sim_node", "tbtl_sim.ros.sim_node"), "--ros-args", "-r", "__ns:=/bare",
                            "-r", "/clock:=/bare/clock", "-p", "watchdog_timeout:=2.0",
                            "-p", "max_consecutive_timeouts:=10"], domain, logs, "bare_sim")
    # A policy node on the wall clock, fed states by the test.
    wall_policy = node_process([*command("policy_node", "tbtl_policy.ros.policy_node"), "--ros-args", "-r", "__ns:=/wall"],
                              domain, logs, "wall_policy")
    client = Client(domain)
    yield {"domain": domain, "client": client, "logs": logs, "nodes": [sim, policy, learner, bare_sim, wall_policy]}
    client.close()
    for process in (learner, policy, sim, bare_sim, wall_policy):
        process.stop()


def test_bad_input_campaign(system):
    client, node = system["client"], system["client"].node
    rng = np.random.default_rng(42)
    refusals: list[str] = []  # the reason each refused input was given (goals: their rejection)

    def expect_error(ok: bool, message: str) -> None:
        assert not ok, f"a bad input was accepted: {message}"
        assert message.strip(), "a bad input was refused without a reason"
        refusals.append(message)

    set_policy = node.create_client(SetPolicy, "/tbtl/set_policy")
    reset = node.create_client(ResetTask, "/tbtl/reset_task")
    load = node.create_client(LoadLatentSkills, "/tbtl/load_latent_skills")
    run = GoalSender(node, RunEpisode, "/tbtl/run_episode")
    learn = GoalSender(node, Learn, "/tbtl/learn")
    params = {n: node.create_client(SetParameters, f"/tbtl/{n}/set_parameters")
              for n in ("sim_node", "policy_node", "learner_node")}
    for c in (set_policy, reset, load, *params.values()):
        assert c.wait_for_service(timeout_sec=30.0), c.srv_name
    assert run.wait_for_server(timeout_sec=30.0) and learn.wait_for_server(timeout_sec=30.0)

    for msg in bad_policy_messages(rng):
        answer = client.call(set_policy, SetPolicy.Request(weights=msg))
        expect_error(answer.success, answer.message)
    for spec in bad_task_specs(rng):
        answer = client.call(reset, ResetTask.Request(task=spec))
        expect_error(answer.success, answer.message)
    for duration in (-1.0, -1e9, math.nan, math.inf, -math.inf, 600.001, 1e6, -1e-9):
        accepted, result = client.goal(run, RunEpisode.Goal(duration=duration))  # the client learns why
        assert accepted and result.status == GoalStatus.STATUS_ABORTED
        expect_error(result.result.accepted_task, result.result.result.fault)
        assert "invalid goal" in result.result.result.fault
    bad_goals = [Learn.Goal(family=f, method="scratch") for f in ("", "juggle", "BIC", "x" * 1000)]
    bad_goals += [Learn.Goal(family="bic", method=m) for m in ("", "magic", "Tensor", "curriculum")]
    bad_goals += [Learn.Goal(family="bic", method="tensor", evaluator=e) for e in ("gpu", "ROS", "cluster")]
    bad_goals += [Learn.Goal(family="bic", method="curriculum", curriculum=c) for c in (["juggle"], ["reach", ""])]
    bad_goals += [Learn.Goal(family="bic", method="scratch", target_task_count=n) for n in (51, 1000, 2**31)]
    bad_goals += [Learn.Goal(family="bic", method="scratch", rollout_budget=n) for n in (10**7 + 1, 2**32 - 1)]
    for goal in bad_goals:
        accepted, result = client.goal(learn, goal)
        assert accepted and result.status == GoalStatus.STATUS_ABORTED
        expect_error(result.result.success, result.result.message)
        assert result.result.message.startswith("invalid goal: ")
    (system["logs"] / "bad_artifacts").mkdir()
    artifacts = write_bad_artifacts(system["logs"] / "bad_artifacts")
    for path in artifacts:
        answer = client.call(load, LoadLatentSkills.Request(path=path))
        expect_error(answer.success, answer.message)
    for path in artifacts[:8]:  # the same files as a Learn source: accepted, then aborted with the reason
        accepted, result = client.goal(learn, Learn.Goal(family="bic", method="tensor", source_artifact=path,
                                                         target_task_count=1, rollout_budget=10))
        assert accepted
        expect_error(result.result.success, result.result.message)
    for name, parameter in bad_parameters():
        answer = client.call(params[name], SetParameters.Request(parameters=[parameter]))
        expect_error(answer.results[0].successful, answer.results[0].reason)

    # Commands: a sim with no policy, every tick answered with a bad command by the test: a non-finite one
    # on even ticks (the sim must refuse it: the safe stop, counted), a huge finite one on odd ticks (clamped).
    states: list[ArmState] = []
    publisher = node.create_publisher(AccelStamped, "/bare/ee_accel_cmd", RELIABLE)
    non_finite, huge = [math.nan, math.inf, -math.inf], [1e308, -1e308, 1e6, -1e6]
    only_nan = [False]

    def answer_badly(state: ArmState) -> None:
        states.append(state)
        if state.in_episode:
            cmd = AccelStamped()
            cmd.header.stamp = state.header.stamp
            k = state.tick
            bad = only_nan[0] or k % 2 == 0
            cmd.accel.linear.x = non_finite[k % 3] if bad else huge[k % 4]
            cmd.accel.linear.z = huge[(k + 1) % 4]
            publisher.publish(cmd)

    node.create_subscription(ArmState, "/bare/arm_state", answer_badly, qos_profile_sensor_data)
    bare_run = GoalSender(node, RunEpisode, "/bare/run_episode")
    assert bare_run.wait_for_server(timeout_sec=30.0)
    wait_until(lambda: publisher.get_subscription_count() > 0, 20.0, "the bare sim's command subscription")
    accepted, result = client.goal(bare_run, RunEpisode.Goal(duration=2.0), timeout=120.0)
    episode_result = result.result.result
    assert accepted and episode_result.ticks == 240 and episode_result.fault == "", episode_result
    assert episode_result.command_timeouts == 120  # every non-finite command refused by the sim, none used
    assert episode_result.action_cost > 0.0  # the huge finite ones were executed, clamped
    episode = [s for s in states if s.in_episode]
    for s in episode:
        assert all(math.isfinite(v) for v in (*s.position, *s.velocity))
        assert max(abs(v) for v in s.velocity) <= 4.0 + 1e-9
        assert -0.7 <= s.position[0] <= 0.7 and -0.5 <= s.position[1] <= 0.5
    # Non-finite commands only: the watchdog's rule ends the episode after 10 ticks (this sim's
    # max_consecutive_timeouts), braked to rest.
    only_nan[0] = True
    accepted, result = client.goal(bare_run, RunEpisode.Goal(duration=2.0), timeout=120.0)
    episode_result = result.result.result
    assert accepted and "no valid command for 10 consecutive ticks" in episode_result.fault, episode_result
    # refused (non-finite: 120) or clamped (huge: the other 240 - 120, bounded states above), then the 10 refused
    neutralised = 240 + episode_result.command_timeouts

    # States with NaN to a policy node on the wall clock: no non-finite command may come out, while
    # the valid states in between are answered (so the node is really running its loop).
    commands: list[AccelStamped] = []
    node.create_subscription(AccelStamped, "/wall/ee_accel_cmd", commands.append, RELIABLE)
    wall_set_policy = node.create_client(SetPolicy, "/wall/set_policy")
    assert wall_set_policy.wait_for_service(timeout_sec=30.0)
    assert client.call(wall_set_policy, SetPolicy.Request(weights=PolicyWeights(**good_policy_fields()))).success
    fake_state = node.create_publisher(ArmState, "/wall/arm_state", qos_profile_sensor_data)
    wait_until(lambda: fake_state.get_subscription_count() > 0, 20.0, "the wall policy's state subscription")
    nan_stamps, valid_stamps = set(), set()
    for k in range(240):
        bad = [math.nan, math.inf, -math.inf][k % 3]
        nan_state = k % 2 == 0
        state = ArmState(in_episode=True, tick=k, episode_time=k * DT,
                         position=[bad, 0.0] if nan_state else [0.0, 0.0], velocity=[0.0, bad] if nan_state else [0.0, 0.0])
        state.header.stamp = node.get_clock().now().to_msg()
        (nan_stamps if nan_state else valid_stamps).add((state.header.stamp.sec, state.header.stamp.nanosec))
        fake_state.publish(state)
        time.sleep(DT)
    time.sleep(0.5)
    answered = {(c.header.stamp.sec, c.header.stamp.nanosec) for c in commands}
    assert answered & valid_stamps, "the wall-clock policy answered no valid state"
    assert not answered & nan_stamps, "a NaN state was answered"
    assert all(math.isfinite(c.accel.linear.x) and math.isfinite(c.accel.linear.z) for c in commands)
    neutralised += len(nan_stamps)

    # Measured, not counted along: refusals come from the servers' answers, neutralised inputs from the
    # sim's own count of refused commands and from the policy's silence on NaN states.
    assert len(refusals) + neutralised >= 1000, (len(refusals), neutralised)
    for process in system["nodes"]:
        assert process.running(), process.log()
    # Everything still serves: a normal episode runs and succeeds.
    commander = EpisodeCommander(context=client.context, node_name="reliability_commander")
    try:
        commander.wait_for_servers(20.0)
        variant = TaskVariant("reach", (0.2, 0.1))
        with ArmWorld() as world:
            weights = imitation_policy(variant, world)
        assert commander.run(variant, weights).success
    finally:
        commander.close()
    print(f"bad-input campaign: {len(refusals)} inputs refused with a reason, {neutralised} neutralised, 0 crashes")


def test_policy_stalled_the_watchdog_brakes_within_three_periods(tmp_path):
    """SIGSTOP (a hung process), not a kill: the first tick without a command already brakes."""
    domain = new_domain_id()
    sim = start_sim(domain, tmp_path, "watchdog_timeout:=0.1")
    policy = start_policy(domain, tmp_path)
    client = Client(domain)
    commander = EpisodeCommander(context=client.context)
    states: list[ArmState] = []
    client.node.create_subscription(ArmState, "/tbtl/arm_state", states.append, qos_profile_sensor_data)
    try:
        commander.wait_for_servers(30.0)
        variant = TaskVariant("reach", (0.5, 0.4))
        w = np.zeros((28, 2))
        w[:26], w[26], w[27] = 0.2, 400.0, 40.0  # moves up and forward for the whole episode
        commander.reset_task(variant)
        commander.set_policy(w)
        results = []
        runner = threading.Thread(target=lambda: results.append(commander.run_episode()))
        runner.start()
        wait_until(lambda: any(s.in_episode and s.tick >= 30 for s in states), 30.0, "the episode to get going")
        policy.proc.send_signal(signal.SIGSTOP)
        runner.join(60.0)
        policy.proc.send_signal(signal.SIGCONT)
        result = results[0]
        assert "policy not responding" in result.fault
        first_timeout = result.ticks - result.command_timeouts
        by_tick = {s.tick: s for s in states if s.in_episode}
        speed = {k: max(abs(v) for v in by_tick[k].velocity) for k in by_tick}
        # The command before the stall may still have been applied once; from then on it only brakes.
        assert all(speed[k + 1] <= speed[k] + 1e-12 for k in range(first_timeout + 1, result.ticks)
                   if k in speed and k + 1 in speed)  # (sensor-data QoS: a state may be missing)
        wait_until(lambda: not states[-1].in_episode and list(states[-1].velocity) == [0.0, 0.0], 5.0,
                   "an idle state at rest")
    finally:
        commander.close()
        client.close()
        policy.stop()
        sim.stop()


def test_sim_killed_the_ros_evaluator_retries_and_counts_the_failure(tmp_path):
    domain = new_domain_id()
    sim = start_sim(domain, tmp_path)
    policy = start_policy(domain, tmp_path)
    client = Client(domain)
    evaluator = RosEvaluator(context=client.context, server_timeout=20.0, retries=1, episode_timeout=10.0)
    variant = target_variants("reach", 1)[0]
    w = np.zeros((28, 2))
    w[26], w[27] = 400.0, 40.0
    try:
        assert evaluator.evaluate([RolloutJob(variant, w)])[0].fault == ""
        sim.stop(signal.SIGKILL)
        results = []
        worker = threading.Thread(target=lambda: results.append(evaluator.evaluate([RolloutJob(variant, w)])[0]))
        worker.start()
        time.sleep(1.0)
        sim = start_sim(domain, tmp_path, name="sim_node_restarted")  # restarted: the retry succeeds
        worker.join(120.0)
        assert results and results[0].fault == "" and results[0].ticks == 600
        sim.stop(signal.SIGKILL)  # gone for good: the rollout is counted as failed, not scored
        failed = evaluator.evaluate([RolloutJob(variant, w)])[0]
        assert "episode failed after 2 attempts" in failed.fault and math.isnan(failed.cost)
        assert evaluator.failures == 1
        learner = new_run("scratch", [variant], budget=16, seed=0)
        learner.step(_OneShotEvaluator(failed))
        # charged to the budget, counted as failed, scored with FAILED_COST in the fitness but not in the total cost
        assert learner.rollouts_used == 16 and learner.failed_rollouts == 16 and learner.total_cost == 0.0
        assert learner.result().costs[0] == math.inf
    finally:
        evaluator.close()
        client.close()
        policy.stop()
        sim.stop()


class Stalls:
    """While active, SIGSTOP a node's process for ``pause`` s every ``every`` s (a machine that delays it):
    any tick waiting in a pause gets its command later than a watchdog shorter than the pause."""

    def __init__(self, proc, every: float = 0.1, pause: float = 0.03) -> None:
        self.proc, self.every, self.pause = proc, every, pause
        self.done = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self.done.wait(self.every):
            self.proc.send_signal(signal.SIGSTOP)
            try:
                self.done.wait(self.pause)
            finally:
                self.proc.send_signal(signal.SIGCONT)

    def __enter__(self) -> Stalls:
        self.thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self.done.set()
        self.thread.join(5.0)
        self.proc.send_signal(signal.SIGCONT)


def test_a_lockstep_command_too_late_makes_the_ros_evaluator_run_the_episode_again(tmp_path):
    """A loaded machine (CI) once delayed one tick's command past the watchdog: the sim braked there and
    the rollout's cost differed from the in-process one. Such an episode is now refused and run again,
    and scored as failed if it never runs undisturbed (here: the policy process stopped for 30 ms every
    100 ms against a 5 ms watchdog; a bare 1 ms watchdog was not enough, most round trips meet it)."""
    domain = new_domain_id()
    sim = start_sim(domain, tmp_path, "watchdog_timeout:=0.005", "max_consecutive_timeouts:=1000000")
    policy = start_policy(domain, tmp_path)
    client = Client(domain)
    commander = EpisodeCommander(context=client.context)
    evaluator = RosEvaluator(context=client.context, server_timeout=20.0, retries=1, episode_timeout=60.0)
    variant = target_variants("reach", 1)[0]
    w = np.zeros((28, 2))
    w[26], w[27] = 400.0, 40.0
    try:
        commander.wait_for_servers(20.0)
        with Stalls(policy.proc):
            disturbed = commander.run(variant, w)  # as the evaluator took it before: finite, braked at the late ticks
            assert disturbed.ticks == 600 and disturbed.command_timeouts > 0 and math.isfinite(disturbed.cost)
            failed = evaluator.evaluate([RolloutJob(variant, w)])[0]
        assert "episode failed after 2 attempts" in failed.fault and "too late" in failed.fault, failed.fault
        assert math.isnan(failed.cost) and not failed.success and evaluator.failures == 1
    finally:
        evaluator.close()
        commander.close()
        client.close()
        policy.stop()
        sim.stop()
    assert "ticks got no command within watchdog_timeout" in sim.log_path.read_text()


@pytest.fixture
def fake_sim():
    """An in-process stand-in for the sim's servers under /tbtl (a node the test gives servers to,
    spun by its own executor) and an EpisodeCommander talking to it over DDS."""
    domain = new_domain_id()
    server_context = init_context(domain)
    server = rclpy.create_node("fake_sim", namespace="/tbtl", context=server_context)
    executor = rclpy.executors.MultiThreadedExecutor(num_threads=2, context=server_context)
    executor.add_node(server)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    client_context = init_context(domain)
    commander = EpisodeCommander(context=client_context)
    try:
        yield server, commander
    finally:
        commander.close()
        executor.shutdown(timeout_sec=2.0)
        server.destroy_node()
        rclpy.try_shutdown(context=client_context)
        rclpy.try_shutdown(context=server_context)


def test_an_unanswered_service_request_is_sent_again(fake_sim):
    """A server that has not yet discovered the client's response reader drops the answer (seen in
    CI right after start-up); the commander sends an idempotent request again instead of failing."""
    server, commander = fake_sim
    requests, answered = [], []

    def on_reset(request, response):
        requests.append(request.task.family)
        if len(requests) == 1 or request.task.family == "throw":
            time.sleep(3.0)  # this answer comes after the commander gave up on it
        response.success = True
        answered.append(request.task.family)
        return response

    server.create_service(ResetTask, "reset_task", on_reset,
                          callback_group=rclpy.callback_groups.ReentrantCallbackGroup())
    assert commander._reset.wait_for_service(timeout_sec=20.0)
    started = time.monotonic()
    commander.reset_task(target_variants("reach", 1)[0], timeout=10.0)
    assert requests == ["reach", "reach"] and 1.0 <= time.monotonic() - started < 3.0
    started = time.monotonic()
    with pytest.raises(NoAnswer, match="reset_task: no answer within 2.5 s"):  # never in time: sent
        commander.reset_task(target_variants("throw", 1)[0], timeout=2.5)  # after 1 s, given up at 2.5 s
    assert requests[2:] == ["throw", "throw"] and 2.4 <= time.monotonic() - started < 3.5
    wait_until(lambda: len(answered) == len(requests), 10.0, "the slow answers")


def test_a_goal_whose_answer_was_lost_is_followed_by_its_status(fake_sim):
    """The same race on an action: the server accepts and runs the goal but its answer is lost (here
    dropped on the client's side). The commander takes the goal's entry on the status topic as the
    answer and gets the episode's result."""
    server, commander = fake_sim

    def execute(goal_handle):
        time.sleep(0.3)
        goal_handle.succeed()
        return RunEpisode.Result(result=EpisodeResultMsg(family="reach", ticks=7, cost=1.5), accepted_task=True)

    ActionServer(server, RunEpisode, "run_episode", execute,
                 callback_group=rclpy.callback_groups.ReentrantCallbackGroup())
    assert commander._run.wait_for_server(timeout_sec=20.0)
    assert commander.run_episode(duration=1.0).ticks == 7  # answered normally
    send = commander._run.client.send_goal_async
    commander._run.client.send_goal_async = lambda *a, **k: (send(*a, **k), rclpy.task.Future())[1]  # lost
    started = time.monotonic()
    result = commander.run_episode(duration=1.0)
    assert result.ticks == 7 and result.cost == 1.5 and time.monotonic() - started < 5.0
    commander._run.client.send_goal_async = lambda *a, **k: rclpy.task.Future()  # never reached the server
    with pytest.raises(NoAnswer, match="run_episode goal: no answer within 1 s"):
        commander._run.send(RunEpisode.Goal(duration=1.0), None, 1.0, "run_episode goal")


class _OneShotEvaluator:
    def __init__(self, result) -> None:
        self.result = result

    def evaluate(self, jobs):
        return [self.result] * len(jobs)


def test_learner_killed_mid_run_resumes_and_ends_as_uninterrupted(tmp_path):
    domain = new_domain_id()
    runs = tmp_path / "runs"

    def start_learner():
        return node_process([*command("learner_node", "tbtl_learner.ros.learner_node"), "--ros-args",
                            "-p", f"runs_dir:={runs}"], domain, tmp_path, f"learner_{time.monotonic_ns()}")

    goal = Learn.Goal(family="reach", method="scratch", target_task_count=2, rollout_budget=320, seed=5,
                      evaluator="inprocess")
    learner = start_learner()
    client = Client(domain)
    progress: list[LearningProgress] = []
    client.node.create_subscription(LearningProgress, "/tbtl/learner/progress", progress.append, 100)
    action = GoalSender(client.node, Learn, "/tbtl/learn")
    try:
        assert action.wait_for_server(timeout_sec=30.0)
        action.client.send_goal_async(goal)
        wait_until(lambda: any(p.generation >= 4 for p in progress), 120.0, "four generations")
        learner.stop(signal.SIGKILL)
        killed_at = max(p.generation for p in progress)
        checkpoint = runs / "reach__scratch__5" / "checkpoint.pkl"
        saved = LearningRun.load(checkpoint)
        assert killed_at - saved.generation <= 1  # at most one generation lost
        learner = start_learner()
        wait_until(lambda: "ready: learn action" in learner.log(), 30.0, "the restarted learner")
        # The killed server lingers on the graph until its DDS lease ends, so being "ready" says
        # nothing about the new one: a goal sent before the new server is matched gets no answer.
        # A goal without an answer within 10 s is sent again (up to four times).
        for attempt in range(4):
            time.sleep(1.0 + attempt)
            try:
                accepted, result = client.goal(action, goal, timeout=180.0)
                break
            except NoAnswer:
                if attempt == 3:
                    raise
        assert accepted and result.result.success
    finally:
        client.close()
        learner.stop()
    uninterrupted = new_run("scratch", target_variants("reach", 2), budget=320, seed=5)
    expected = uninterrupted.run(InProcessEvaluator())
    resumed = LearningRun.load(checkpoint).result()
    assert np.array_equal(resumed.weights, expected.weights)
    assert resumed.total_cost == expected.total_cost and resumed.rollouts_used == expected.rollouts_used
    assert result.result.final_progress.best_cost == pytest.approx(float(expected.costs.min()))
