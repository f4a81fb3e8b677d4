"""The native vector env is SyncVectorEnv over the single env, step for step and bit for bit."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import mecanum_gym  # noqa: F401
from mecanum_gym.vector_env import MecanumTrackVectorEnv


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


def test_large_batches_take_the_parallel_kernel_and_give_the_same_rows() -> None:
    from mecanum_gym import kernel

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
