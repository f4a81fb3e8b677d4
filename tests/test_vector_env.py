"""The native vector env is SyncVectorEnv over the single env, step for step and bit for bit."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import mecanum_gym  # noqa: F401
from mecanum_gym.envs.vector_env import MecanumTrackVectorEnv


def assert_same_infos(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for key in a:
        assert a[key].dtype == b[key].dtype, key
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def make_pair(n: int, **kwargs: object) -> tuple[gym.vector.VectorEnv, gym.vector.VectorEnv]:
    native = gym.make_vec("MecanumTrack-v0", num_envs=n, **kwargs)
    sync = gym.make_vec("MecanumTrack-v0", num_envs=n, vectorization_mode="sync", **kwargs)
    assert isinstance(native.unwrapped, MecanumTrackVectorEnv)
    assert native.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    return native, sync


@pytest.mark.parametrize("scenario", ["randomized", "paper", "randomized_s2r"])
def test_native_matches_sync_through_terminations_and_autoresets(scenario: str) -> None:
    n = 5
    native, sync = make_pair(n, scenario=scenario, duration=0.4, error_bound=1.05)
    obs_n, info_n = native.reset(seed=11)
    obs_s, info_s = sync.reset(seed=11)
    np.testing.assert_array_equal(obs_n, obs_s)
    assert_same_infos(info_n, info_s)
    actions = np.random.default_rng(0).uniform(-1.5, 1.5, (120, n, 4)).astype(np.float32)
    ended = restarted = 0
    for action in actions:
        out_n, out_s = native.step(action), sync.step(action)
        for x, y in zip(out_n[:4], out_s[:4], strict=True):
            assert x.dtype == y.dtype
            np.testing.assert_array_equal(x, y)
        assert_same_infos(out_n[4], out_s[4])
        ended += int(np.sum(out_n[2] | out_n[3]))
        restarted += int(np.sum(out_n[4]["time"] == 0.0))
    assert ended >= n and restarted >= n  # the run crossed autoresets in every row


def test_partial_reset_with_reset_mask() -> None:
    native, sync = make_pair(3, scenario="randomized")
    native.reset(seed=0)
    sync.reset(seed=0)
    action = np.full((3, 4), 0.2, dtype=np.float32)
    for _ in range(5):
        native.step(action)
        sync.step(action)
    mask = np.array([False, True, False])
    obs_n, info_n = native.reset(options={"reset_mask": mask})
    obs_s, info_s = sync.reset(options={"reset_mask": mask.copy()})
    np.testing.assert_array_equal(obs_n, obs_s)
    assert_same_infos(info_n, info_s)
    np.testing.assert_array_equal(native.step(action)[0], sync.step(action)[0])


def test_seed_list_and_rows_are_independent_of_the_batch() -> None:
    batch = MecanumTrackVectorEnv(3, scenario="randomized")
    obs_batch, _ = batch.reset(seed=[5, 9, 2])
    alone = MecanumTrackVectorEnv(1, scenario="randomized")
    obs_alone, _ = alone.reset(seed=[9])
    np.testing.assert_array_equal(obs_batch[1], obs_alone[0])
    action = np.random.default_rng(1).uniform(-1, 1, (3, 4)).astype(np.float32)
    for _ in range(30):
        obs_batch = batch.step(action)[0]
        obs_alone = alone.step(action[1:2])[0]
    np.testing.assert_array_equal(obs_batch[1], obs_alone[0])


@pytest.mark.slow
def test_large_batches_take_the_parallel_kernel_and_give_the_same_rows() -> None:
    from mecanum_gym.physics import kernel

    n = kernel.PARALLEL_MIN_ROWS
    big = MecanumTrackVectorEnv(n, scenario="randomized")
    big.reset(seed=0)
    small = MecanumTrackVectorEnv(2, scenario="randomized")
    small.reset(seed=[0, n - 1])
    action = np.random.default_rng(2).uniform(-1, 1, (n, 4)).astype(np.float32)
    for _ in range(20):
        obs_big = big.step(action)[0]
        obs_small = small.step(action[[0, n - 1]])[0]
    np.testing.assert_array_equal(obs_big[[0, n - 1]], obs_small)


def test_vector_env_rejects_bad_actions_and_render_modes() -> None:
    env = MecanumTrackVectorEnv(2)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(2, 4\)"):
        env.step(np.zeros((4,), dtype=np.float32))
    bad = np.zeros((2, 4), dtype=np.float32)
    bad[1, 2] = np.nan
    with pytest.raises(ValueError, match=r"finite.*row 1"):
        env.step(bad)
    with pytest.raises(ValueError, match="render"):
        MecanumTrackVectorEnv(2, render_mode="rgb_array")
    with pytest.raises(ValueError, match="seed list"):
        env.reset(seed=[1, 2, 3])


def test_step_before_reset_raises_reset_needed_as_sync_does() -> None:
    native, sync = make_pair(3)
    for env in (native, sync):
        with pytest.raises(gym.error.ResetNeeded):
            env.step(np.zeros((3, 4), dtype=np.float32))
    # A first reset of some robots only (SyncVectorEnv cannot batch the others' missing observations).
    native.reset(seed=0, options={"reset_mask": np.array([True, False, True])})
    with pytest.raises(gym.error.ResetNeeded, match=r"robots \[1\] were never reset"):
        native.step(np.zeros((3, 4), dtype=np.float32))
    native.reset(options={"reset_mask": np.array([False, True, False])})
    native.step(np.zeros((3, 4), dtype=np.float32))


def test_np_random_seed_is_per_robot_as_in_sync() -> None:
    native, sync = make_pair(4)
    for env in (native, sync):
        env.reset(seed=42)
        assert env.np_random_seed == (42, 43, 44, 45)
        env.reset()  # an unseeded reset keeps the seeds
        assert env.np_random_seed == (42, 43, 44, 45)
        env.reset(seed=[7, None, 9, None])
        assert env.np_random_seed == (7, 43, 9, 45)
        assert len(env.np_random) == 4 and all(isinstance(g, np.random.Generator) for g in env.np_random)
    fresh = MecanumTrackVectorEnv(3)
    seeds = fresh.np_random_seed  # drawn on first access, as Env.np_random_seed
    assert len(set(seeds)) == 3 and all(isinstance(s, int) and s >= 0 for s in seeds)
    assert fresh.np_random_seed == seeds


def test_get_attr_set_attr_and_call_as_sync() -> None:
    native, sync = make_pair(3, scenario="heavy_payload")
    native.reset(seed=0)
    sync.reset(seed=0)
    for name in ("torque_limit", "control_period", "nominal_robot", "observation_space", "action_space"):
        assert native.get_attr(name) == sync.get_attr(name), name
        assert native.call(name) == sync.call(name), name
    assert native.get_attr("np_random_seed") == sync.get_attr("np_random_seed") == (0, 1, 2)
    for env in (native, sync):
        env.set_attr("label", ["a", "b", "c"])
        assert env.get_attr("label") == ("a", "b", "c")
        env.set_attr("label", "z")
        assert env.call("label") == ("z", "z", "z")
        env.set_attr("scale", [lambda k, i=i: i * k for i in range(3)])
        assert env.call("scale", 10) == (0, 10, 20)
        with pytest.raises(ValueError, match="length equal to the number of environments"):
            env.set_attr("label", ["a", "b"])
        with pytest.raises(AttributeError):
            env.get_attr("no_such_attribute")
    # Each robot's generator can be replaced, and the replacement drives its next episode.
    generators = [np.random.default_rng(5) for _ in range(3)]
    native.set_attr("np_random", generators)
    sync.set_attr("np_random", [np.random.default_rng(5) for _ in range(3)])
    assert native.np_random_seed == sync.np_random_seed == (-1, -1, -1)
    np.testing.assert_array_equal(native.reset()[0], sync.reset()[0])
    with pytest.raises(NotImplementedError, match="share one scenario"):
        native.set_attr("torque_limit", 5.0)
    with pytest.raises(NotImplementedError, match="rows of one batch"):
        native.call("reset")


def test_reset_mask_and_action_errors_have_sync_types_and_messages() -> None:
    native, sync = make_pair(3)
    native.reset(seed=0)
    sync.reset(seed=0)
    cases = [
        ([True, False, True], TypeError, "must be a numpy array"),
        (np.array([1, 0, 1]), TypeError, "must have `dtype=np.bool_`, got int64"),
        (np.array([True]), ValueError, r"must have shape `\(3,\)`, got \(1,\)"),
        (np.array([False, False, False]), ValueError, "at least one True value"),
    ]
    for mask, error, message in cases:
        for env in (native, sync):
            with pytest.raises(error, match=message):
                env.reset(options={"reset_mask": mask})
    for env in (native, sync):
        with pytest.raises(TypeError):
            env.step(0)
        with pytest.raises(ValueError):
            env.step(np.zeros((2, 4), dtype=np.float32))
        with pytest.raises(ValueError, match="reset options must be a dict"):
            env.reset(options="x")


def test_max_episode_steps_truncates_as_the_time_limit_of_sync() -> None:
    native, sync = make_pair(2, scenario="nominal", max_episode_steps=5)
    assert native.unwrapped.max_episode_steps == 5
    for env in (native, sync):
        env.reset(seed=0)
        truncations = [env.step(np.zeros((2, 4), dtype=np.float32))[3].tolist() for _ in range(6)]
        assert truncations == [[False, False]] * 4 + [[True, True], [False, False]]
    assert gym.make_vec("MecanumTrack-v0", num_envs=2).unwrapped.max_episode_steps == 3000
    assert MecanumTrackVectorEnv(2, max_episode_steps=-1).max_episode_steps is None
    with pytest.raises(TypeError, match="max_episode_steps must be an int"):
        MecanumTrackVectorEnv(2, max_episode_steps=5.0)
    with pytest.raises(ValueError, match="max_episode_steps must be positive"):
        MecanumTrackVectorEnv(2, max_episode_steps=0)


@pytest.mark.parametrize("n", [4, 4096])
def test_infos_are_the_callers_own_arrays_and_masks(n: int) -> None:
    env = MecanumTrackVectorEnv(n, scenario="paper", error_bound=1.05, duration=0.3)
    assert env._info_copies.one_buffer == (n == 4096)  # both ways of copying
    _, infos = env.reset(seed=3)
    kept = [(infos, {key: value.copy() for key, value in infos.items()})]
    actions = np.random.default_rng(1).uniform(-1.5, 1.5, (130, n, 4)).astype(np.float32)
    terminated_seen = False
    for k, action in enumerate(actions):
        _, _, terminated, _, infos = env.step(action)
        for key, value in env.sim.info_arrays().items():
            np.testing.assert_array_equal(infos[key], value, err_msg=key)
            assert infos[key].flags.c_contiguous and infos[key].flags.writeable, key
        if terminated.any():
            terminated_seen = True
            reasons = [env.sim.termination_reason(i) for i in range(n)]
            assert infos["termination_reason"].tolist() == reasons
            np.testing.assert_array_equal(infos["_termination_reason"], terminated)
        # each mask is its own array: a consumer that writes one changes no other
        infos["_pose"][:] = False
        assert infos["_time"].all() and infos["_pose"].sum() == 0
        infos["_pose"][:] = True
        if k % 20 == 0 or terminated.any():
            kept.append((infos, {key: value.copy() for key, value in infos.items()}))
    assert terminated_seen
    for infos, copies in kept:  # no later step changed an earlier one's arrays
        for key, value in copies.items():
            assert_same_infos({key: infos[key]}, {key: value})
