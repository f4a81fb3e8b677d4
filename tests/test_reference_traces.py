"""Rollouts of every preset reproduce recorded traces, to within what rounding can do.

``tests/data/reference_traces.npz`` holds, for every preset and two seeds, a strided episode of
the single env and a short run of the vector env across terminations and autoresets, under a
frozen tracking law (:func:`tracking_law`).

**What rounding can do.** Another CPU, another libm or another compilation target (numba compiles
for the host: FMA, AVX-512) rounds some operations differently, by an ulp. The recording measures
what such differences grow to: it replays each case :data:`ENSEMBLE` times with every action
multiplied by ``1 + ROUNDING * n``, ``n`` standard normal, fresh at every step, and keeps, per
quantity and record, the largest deviation from the unperturbed run (its *spread*). A run on
another machine must then agree with the recording to within :data:`SAFETY` times the spread so
far (its running maximum), plus two ulps of the value (float32 entries of the observation flip
their last bit when a float64 difference crosses a rounding boundary). Booleans and counts agree
exactly.

**Horizon.** Where a trace is sensitive beyond linear growth (a wheel of the dry-friction model
stopping one step earlier, an encoder count flipping), the spread leaves the linear regime, and a
bound loose enough for what follows would also accept a change of physics. The comparison
therefore stops at the first record where some quantity's spread exceeds :data:`LINEAR_LIMIT`
times its scale; before it, the bounds stay tight. ``test_the_horizon_covers_...`` holds every
case to a minimum horizon, so that no trace is compared over nothing.

**Sensitivity.** The frozen law reads the float64 state from ``info``, not the float32
observation: fed back, a float32 entry whose last bit flips moves the action by about 1e-7
relative, as much as a 1e-8 relative change of the mass does, and no bound could tell the two
apart. ``test_a_1e_8_change_of_the_mass_is_caught`` shows that such a change fails every case,
and ``test_another_rounding_of_the_same_physics_passes`` that a rollout under an independent
rounding perturbation passes them.

**Same machine, bit for bit.** ``MECANUM_EXACT_TRACES=1 pytest tests/test_reference_traces.py``
compares every array bit for bit instead: it holds on the machine that recorded the traces (the
file keeps its CPU and flags under ``meta/``).

``python tests/test_reference_traces.py --margins`` prints, per trace, the largest share of its
bound that this machine's rollout uses and that a 1e-8 change of the mass uses (above 1 fails).
``python tests/test_reference_traces.py`` records them all again, spreads included (only ever
from a commit whose rollouts are known to be right).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Mapping
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

import mecanum_gym
from mecanum_gym.env import MecanumTrackEnv
from mecanum_gym.jit import host_cpu
from mecanum_gym.robot import inverse_kinematics_matrix
from mecanum_gym.scenarios import PRESETS
from mecanum_gym.trajectories import evaluate_row
from mecanum_gym.vector_env import MecanumTrackVectorEnv

TRACES = Path(__file__).parent / "data" / "reference_traces.npz"
SEEDS = (3, 2027)
#: 17 s: through the ``paper`` disturbance window (10-16 s); every 50th record is kept.
STEPS = 1700
STRIDE = 50
INFO_KEYS = (
    "time", "pose", "reference", "wheel_speeds", "torque_command", "torque", "disturbance", "saturated",
    "body_velocity", "wheel_slip", "traction_force",
)  # fmt: skip
VECTOR_SCENARIOS: dict[str, Any] = {
    "randomized": "randomized",
    "square": "square",
    "kinds": {
        "base": "paper",
        "initial_offset": (0.0, -0.1, 0.0),
        "disturbances": [
            {"name": "square_wave", "amplitude": 3.0, "angular_frequency": 40.0, "phase": 0.3},
            {"name": "impulse", "amplitude": 25.0, "time": 0.105, "duration": 0.033, "wheels": [2]},
            {"name": "step", "amplitude": -4.0, "start": 0.0517, "end": 0.2, "wheels": [1, 3]},
            {"name": "white_noise", "std": 1.0, "start": 0.1, "wheels": [4]},
            {"name": "sine", "amplitude": 2.0, "angular_frequency": 9.0, "start": 0.02},
        ],
    },
    "randomized_s2r": "randomized_s2r",
    "randomized_s2r_slip": "randomized_s2r_slip",
}
VECTOR_STEPS = 70
CASES = [(name, seed) for name in sorted(PRESETS) for seed in SEEDS]
PREFIXES = [f"{name}/{seed}" for name, seed in CASES] + [
    f"vector/{name}" for name in sorted(VECTOR_SCENARIOS)
]

#: Relative size of the ensemble's rounding perturbation of each action: four float64 ulps.
ROUNDING = 4 * 2.0**-53
#: Perturbed replays per case at recording.
ENSEMBLE = 4
#: The bound is this many times the ensemble's spread so far.
SAFETY = 1000.0
#: A trace is compared while every quantity's spread stays below this fraction of its scale.
LINEAR_LIMIT = 1e-9
#: The fewest records of each single-env trace (of 35) and of the vector trace (of 70) compared.
MIN_HORIZON = 10
#: A relative change of the nominal mass that the comparison must catch.
MASS_CHANGE = 1e-8

EXACT = os.environ.get("MECANUM_EXACT_TRACES", "") == "1"

Trace = dict[str, NDArray[Any]]
#: ``jitter(action) -> action``: the ensemble's rounding perturbation, or none.
Jitter = Callable[[NDArray[np.float64]], NDArray[np.float64]] | None


def rounding_jitter(seed: int) -> Callable[[NDArray[np.float64]], NDArray[np.float64]]:
    """Multiply each action by ``1 + ROUNDING * n``, ``n`` standard normal, fresh at each call."""
    rng = np.random.default_rng(seed)
    return lambda action: action * (1.0 + ROUNDING * rng.standard_normal(action.shape))


def tracking_law(
    info: Mapping[str, NDArray[np.float64]], traj: NDArray[np.float64], k: int, torque_limit: float
) -> NDArray[np.float64]:
    """A frozen closed loop on the true float64 state, with a dither that reaches the torque
    limit now and then; ``info`` and ``traj`` (the encoded trajectory rows) with a batch axis.
    """
    pose, reference = np.atleast_2d(info["pose"]), np.atleast_2d(info["reference"])
    times = np.atleast_1d(info["time"])
    ref_velocity = np.array([evaluate_row(row, [t])[1][0] for row, t in zip(traj, times, strict=True)])
    error = reference - pose
    error[:, 2] = np.arctan2(np.sin(error[:, 2]), np.cos(error[:, 2]))
    c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
    world = ref_velocity + 2.0 * error
    body = np.stack([c * world[:, 0] + s * world[:, 1], -s * world[:, 0] + c * world[:, 1], world[:, 2]], 1)
    wheel_ref = body @ inverse_kinematics_matrix(mecanum_gym.RobotParams()).T
    dither = 0.6 * np.sin(0.37 * k + np.arange(4)) ** 9
    return 5.0 * (wheel_ref - np.atleast_2d(info["wheel_speeds"])) / torque_limit + dither


def single_trace(scenario: str, seed: int, jitter: Jitter = None, **kwargs: Any) -> Trace:
    """Strided obs, reward, flags and info of one episode of the single env under :func:`tracking_law`."""
    env = MecanumTrackEnv(scenario, **kwargs)
    obs, info = env.reset(seed=seed)
    rows: dict[str, list[Any]] = {key: [] for key in ("obs", "reward", "terminated", "truncated", *INFO_KEYS)}

    def keep(obs: NDArray[np.float32], reward: float, terminated: bool, truncated: bool, info: Any) -> None:
        for key, value in (("obs", obs), ("reward", reward), ("terminated", terminated),
                           ("truncated", truncated), *((k, info[k]) for k in INFO_KEYS)):  # fmt: skip
            rows[key].append(np.asarray(value))

    keep(obs, 0.0, False, False, info)
    for k in range(STEPS):
        action = tracking_law(info, env.sim.batch.traj, k, env.torque_limit)[0]
        obs, reward, terminated, truncated, info = env.step(action if jitter is None else jitter(action))
        if terminated or truncated or (k + 1) % STRIDE == 0:
            keep(obs, reward, terminated, truncated, info)
        if terminated or truncated:
            break
    return {key: np.array(value) for key, value in rows.items()}


def vector_trace(scenario: str, jitter: Jitter = None, **kwargs: Any) -> Trace:
    """Every step of a vector env of 4 robots crossing terminations and autoresets."""
    env = MecanumTrackVectorEnv(
        4, VECTOR_SCENARIOS[scenario], duration=0.3, error_bound=0.3, physics_substeps=2, **kwargs
    )
    _, infos = env.reset(seed=40)
    out: dict[str, list[Any]] = {}
    for k in range(VECTOR_STEPS):
        action = tracking_law(infos, env.sim.batch.traj, k, env.torque_limit)
        obs, reward, terminated, truncated, infos = env.step(action if jitter is None else jitter(action))
        for key, value in (("obs", obs), ("reward", reward), ("terminated", terminated),
                           ("truncated", truncated), *((k, infos[k]) for k in INFO_KEYS)):  # fmt: skip
            out.setdefault(key, []).append(np.asarray(value))
    return {key: np.array(value) for key, value in out.items()}


def spread(runs: list[Trace], reference: Trace) -> Trace:
    """Per quantity and record, the largest deviation of ``runs`` from ``reference`` (float
    quantities only; a perturbed run shorter than the reference ends the spread with infinity).
    """
    out: Trace = {}
    for key, ref in reference.items():
        if ref.dtype.kind != "f":
            continue
        ref = ref.astype(np.float64).reshape(len(ref), -1)
        worst = np.zeros(len(ref))
        for run in runs:
            value = run[key].astype(np.float64).reshape(len(run[key]), -1)
            n = min(len(value), len(ref))
            worst[:n] = np.maximum(worst[:n], np.abs(value[:n] - ref[:n]).max(axis=1))
            worst[n:] = np.inf
        out[key] = worst
    return out


def horizon(expected: Trace, spreads: Trace) -> int:
    """The records before the first whose spread, in some quantity, exceeds
    :data:`LINEAR_LIMIT` times the quantity's scale (its largest magnitude in the trace).
    """
    length = len(expected["time"])
    for key, worst in spreads.items():
        scale = np.abs(expected[key].astype(np.float64)).max(initial=0.0)
        beyond = np.flatnonzero(worst > LINEAR_LIMIT * max(scale, np.finfo(np.float64).tiny))
        if beyond.size:
            length = min(length, int(beyond[0]))
    return length


def bound_used(value: NDArray[Any], ref: NDArray[Any], spread: NDArray[np.float64]) -> NDArray[np.float64]:
    """``|value - ref|`` over its bound, elementwise: :data:`SAFETY` times the running maximum of the
    record's ``spread``, plus two ulps of the value and 8 float64 ulps of the quantity's scale.
    """
    ref64 = ref.astype(np.float64)
    scale = np.abs(ref64).max(initial=0.0)
    bound = SAFETY * np.maximum.accumulate(spread) + 8 * np.finfo(np.float64).eps * scale
    bound = bound.reshape((len(ref),) + (1,) * (ref.ndim - 1)) + 2 * np.spacing(np.abs(ref)).astype(
        np.float64
    )
    return np.abs(value.astype(np.float64) - ref64) / bound


def largest_bound_used(trace: Trace, expected: Trace, spreads: Trace) -> float:
    """The largest :func:`bound_used` of any float quantity of ``trace`` within the horizon."""
    n = horizon(expected, spreads)
    return max(float(bound_used(trace[key][:n], ref[:n], spreads[key][:n]).max()) for key, ref in
               expected.items() if ref.dtype.kind == "f")  # fmt: skip


def mismatches(trace: Trace, expected: Trace, spreads: Trace, exact: bool = False) -> list[str]:
    """What of ``trace`` disagrees with the recorded ``expected``, within its horizon (bit for bit
    over all of it if ``exact``); empty if nothing does.
    """
    if set(trace) != set(expected):
        return [f"keys {sorted(trace)} != {sorted(expected)}"]
    n = len(expected["time"]) if exact else horizon(expected, spreads)
    found = []
    for key, ref in expected.items():
        value = trace[key]
        if value.dtype != ref.dtype or value.shape[1:] != ref.shape[1:] or len(value) < n:
            found.append(f"{key}: {value.dtype}{value.shape} against {ref.dtype}{ref.shape}")
            continue
        if exact:
            if value.shape != ref.shape or value.tobytes() != ref.tobytes():
                found.append(f"{key}: not bit for bit")
            continue
        value, ref = value[:n], ref[:n]
        if ref.dtype.kind != "f":
            if not np.array_equal(value, ref):
                found.append(f"{key}: first differs at record {np.flatnonzero(value != ref)[0]}")
            continue
        used = bound_used(value, ref, spreads[key][:n])
        if (used > 1).any():
            record = int(np.flatnonzero((used > 1).reshape(n, -1).any(axis=1))[0])
            worst = np.abs(value.astype(np.float64) - ref)[record].max()
            found.append(
                f"{key}: record {record} off by {worst:.3g}, {used[record].max():.3g} times the bound"
            )
    return found


def recorded_case(data: Mapping[str, NDArray[Any]], prefix: str) -> tuple[Trace, Trace]:
    """The recorded trace and spreads under ``prefix/``."""
    trace = {key[len(prefix) + 1 :]: v for key, v in data.items() if key.startswith(f"{prefix}/")}
    spreads = {key[len("spread/") :]: trace.pop(key) for key in list(trace) if key.startswith("spread/")}
    return trace, spreads


def record_case(run: Callable[..., Trace]) -> Trace:
    """``run()``, and its spread under :data:`ENSEMBLE` rounding perturbations, as one flat dict."""
    reference = run()
    spreads = spread([run(jitter=rounding_jitter(member)) for member in range(ENSEMBLE)], reference)
    return {**reference, **{f"spread/{key}": value for key, value in spreads.items()}}


def nominal_mass_changed(scenario: str) -> dict[str, float]:
    """The preset's nominal robot with its mass changed by :data:`MASS_CHANGE` relative."""
    robot = PRESETS[scenario].robot
    return {**robot.to_dict(), "mass": robot.mass * (1.0 + MASS_CHANGE)}


@pytest.fixture(scope="module")
def recorded() -> dict[str, NDArray[Any]]:
    with np.load(TRACES) as data:
        return dict(data)


@pytest.mark.slow
@pytest.mark.parametrize(("scenario", "seed"), CASES)
def test_single_env_reproduces_the_recorded_trace(recorded: dict, scenario: str, seed: int) -> None:
    expected, spreads = recorded_case(recorded, f"{scenario}/{seed}")
    found = mismatches(single_trace(scenario, seed), expected, spreads, exact=EXACT)
    assert not found, f"{scenario} seed {seed} (recorded on {recorded['meta/cpu']}):\n" + "\n".join(found)


@pytest.mark.slow
@pytest.mark.parametrize("scenario", sorted(VECTOR_SCENARIOS))
def test_vector_env_reproduces_the_recorded_trace(recorded: dict, scenario: str) -> None:
    expected, spreads = recorded_case(recorded, f"vector/{scenario}")
    found = mismatches(vector_trace(scenario), expected, spreads, exact=EXACT)
    assert not found, f"vector {scenario} (recorded on {recorded['meta/cpu']}):\n" + "\n".join(found)


def test_the_horizon_covers_every_trace_of_a_smooth_plant(recorded: dict) -> None:
    """Plants without dry friction or encoders are compared over the whole trace, the others over
    at least MIN_HORIZON records.
    """
    for prefix in PREFIXES:
        expected, spreads = recorded_case(recorded, prefix)
        reach, length = horizon(expected, spreads), len(expected["time"])
        preset = PRESETS[prefix.split("/")[0]] if not prefix.startswith("vector/") else None
        smooth = (
            preset is not None and not preset.actuator.coulomb_friction and not preset.sensors.encoder_counts
        )
        assert reach == length if smooth else reach >= MIN_HORIZON, f"{prefix}: {reach} of {length} records"


@pytest.mark.slow
@pytest.mark.parametrize(("scenario", "seed"), CASES)
def test_a_1e_8_change_of_the_mass_is_caught(recorded: dict, scenario: str, seed: int) -> None:
    expected, spreads = recorded_case(recorded, f"{scenario}/{seed}")
    trace = single_trace(scenario, seed, robot=nominal_mass_changed(scenario))
    assert mismatches(trace, expected, spreads), f"{scenario} seed {seed}: a mass change of 1e-8 passed"


@pytest.mark.slow
@pytest.mark.parametrize("scenario", sorted(VECTOR_SCENARIOS))
def test_a_1e_8_change_of_the_mass_is_caught_in_the_vector_env(recorded: dict, scenario: str) -> None:
    expected, spreads = recorded_case(recorded, f"vector/{scenario}")
    base = VECTOR_SCENARIOS[scenario]
    robot = nominal_mass_changed(base if isinstance(base, str) else base["base"])
    assert mismatches(vector_trace(scenario, robot=robot), expected, spreads), scenario


@pytest.mark.slow
@pytest.mark.parametrize(("scenario", "seed"), CASES)
def test_another_rounding_of_the_same_physics_passes(recorded: dict, scenario: str, seed: int) -> None:
    """A rollout under a rounding perturbation the recording did not draw: what another CPU does."""
    expected, spreads = recorded_case(recorded, f"{scenario}/{seed}")
    found = mismatches(
        single_trace(scenario, seed, jitter=rounding_jitter(ENSEMBLE + seed)), expected, spreads
    )
    assert not found, f"{scenario} seed {seed}:\n" + "\n".join(found)


def test_the_exact_mode_refuses_a_one_ulp_change(recorded: dict) -> None:
    expected, spreads = recorded_case(recorded, "paper/3")
    nudged = {**expected, "pose": np.nextafter(expected["pose"], np.inf)}
    assert mismatches(nudged, expected, spreads, exact=True) == ["pose: not bit for bit"]
    assert mismatches(nudged, expected, spreads) == []


def margins() -> None:
    """Print, per trace, the largest share of its bound that this machine's rollout uses, and that a
    rollout with the nominal mass changed by :data:`MASS_CHANGE` uses (above 1 fails).
    """
    with np.load(TRACES) as data:
        recorded = dict(data)
    print(f"recorded on {recorded['meta/cpu']}; run on {host_cpu()}")
    for prefix in PREFIXES:
        expected, spreads = recorded_case(recorded, prefix)
        name = prefix.split("/")[1] if prefix.startswith("vector/") else prefix.split("/")[0]
        base = VECTOR_SCENARIOS[name] if prefix.startswith("vector/") else name
        robot = nominal_mass_changed(base if isinstance(base, str) else base["base"])
        if prefix.startswith("vector/"):
            here, changed = vector_trace(name), vector_trace(name, robot=robot)
        else:
            seed = int(prefix.split("/")[1])
            here, changed = single_trace(name, seed), single_trace(name, seed, robot=robot)
        print(
            f"{prefix:28s} this machine {largest_bound_used(here, expected, spreads):8.3g} of the bound; "
            f"mass x (1 + 1e-8) {largest_bound_used(changed, expected, spreads):8.3g}"
        )


def record() -> None:
    """Record every trace and its spread again."""
    traces: dict[str, Any] = {"meta/cpu": np.array(host_cpu())}
    for name in sorted(VECTOR_SCENARIOS):
        traces |= {f"vector/{name}/{k}": v for k, v in record_case(partial(vector_trace, name)).items()}
    for name, seed in CASES:
        traces |= {f"{name}/{seed}/{k}": v for k, v in record_case(partial(single_trace, name, seed)).items()}
    np.savez_compressed(TRACES, **traces)
    reaches = {prefix: horizon(*recorded_case(traces, prefix)) for prefix in PREFIXES}
    print(f"wrote {TRACES} ({TRACES.stat().st_size / 1e3:.0f} kB) on {traces['meta/cpu']}", file=sys.stderr)
    print(f"records compared per trace: {reaches}", file=sys.stderr)


if __name__ == "__main__":
    if sys.argv[1:] == ["--margins"]:
        margins()
    else:
        record()
