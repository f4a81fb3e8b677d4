"""Training on a mixture of scenarios: ConcatVecEnv, the ``mixture`` key and its training envs.

The concatenation is checked against its parts stepped on their own (built again with the same
seeds), bit for bit, and the seeding rule against envs built by hand with the seeds it promises.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import yaml
from conftest import assert_bitwise_equal, assert_infos_equal
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecMonitor, VecNormalize

import mecanum_gym
from agents import ConcatVecEnv, ResidualSpec, make_training_envs, residual_vec_env
from agents.residual_vec import ResidualVecEnv
from mecanum_gym.envs.env import MecanumTrackEnv
from mecanum_gym.envs.vector_env import MecanumTrackVectorEnv
from train.train import TrainConfig, load_config, main, train

CONFIGS = Path(__file__).resolve().parents[1] / "train" / "configs"
DOCS = Path(__file__).resolve().parents[1] / "docs"

#: Two parts on different scenarios whose episodes end at different steps (0.2 s and 0.3 s).
PAPER = {"scenario": "paper", "duration": 0.2}
S2R = {"scenario": "randomized_s2r", "duration": 0.3}
SPEC = ResidualSpec(base="smc", observe_base=True, history=2)


def residual_part(num_envs: int, kwargs: dict[str, Any], seed: int) -> VecEnv:
    """A residual native batch under VecMonitor, as the training envs are built."""
    return VecMonitor(residual_vec_env(num_envs, kwargs, SPEC, seed=seed, physical_info=False))


def fixed_actions(steps: int, num_envs: int, size: int, seed: int = 7) -> list[np.ndarray]:
    """The same actions for every run: uniform in [-1, 1], drawn once from a fixed seed."""
    rng = np.random.default_rng(seed)
    return [rng.uniform(-1.0, 1.0, size=(num_envs, size)).astype(np.float32) for _ in range(steps)]


def step_parts(parts: list[VecEnv], actions: np.ndarray) -> list[Any]:
    """Step each part on its own with its rows of ``actions`` (the parts in order)."""
    bounds = np.cumsum([0, *(part.num_envs for part in parts)])
    return [part.step(actions[a:b]) for part, a, b in zip(parts, bounds[:-1], bounds[1:], strict=True)]


def flat_episodes(infos: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Infos with VecMonitor's ``episode`` entry as ``episode.r`` and ``episode.l`` (its wall-clock
    ``t`` differs between runs)."""
    out = []
    for info in infos:
        flat = {key: value for key, value in info.items() if key != "episode"}
        if "episode" in info:
            flat.update({f"episode.{k}": info["episode"][k] for k in ("r", "l")})
        out.append(flat)
    return out


def assert_steps_like_the_parts(whole: VecEnv, parts: list[VecEnv], steps: int = 45) -> np.ndarray:
    """Step ``whole`` and, with its rows of the same actions, each part on its own: the same
    observations, rewards, dones and infos (``terminal_observation``, ``episode``), bit for bit.

    :returns: the number of episode ends of each env.
    """
    assert whole.num_envs == sum(part.num_envs for part in parts)
    obs = whole.reset()
    alone = [part.reset() for part in parts]
    assert_bitwise_equal(obs, np.concatenate(alone), "reset observations")
    assert_infos_equal(whole.reset_infos, [i for part in parts for i in part.reset_infos], "reset infos")
    ends = np.zeros(whole.num_envs, dtype=int)
    for t, actions in enumerate(fixed_actions(steps, whole.num_envs, whole.action_space.shape[0])):
        obs, rewards, dones, infos = whole.step(actions)
        expected = step_parts(parts, actions)
        for mine, k, what in ((obs, 0, "observations"), (rewards, 1, "rewards"), (dones, 2, "dones")):
            assert_bitwise_equal(mine, np.concatenate([e[k] for e in expected]), f"step {t} {what}")
        theirs = [info for e in expected for info in e[3]]
        assert_infos_equal(*map(flat_episodes, (infos, theirs)), f"step {t} infos")
        assert_infos_equal(whole.reset_infos, [i for part in parts for i in part.reset_infos], f"step {t}")
        ends += dones
    return ends


def test_concatenation_steps_as_its_parts_alone_across_episode_ends() -> None:
    # Bare residual envs with the physical info: their reset infos are the native env's.
    def parts() -> list[VecEnv]:
        return [residual_vec_env(2, PAPER, SPEC, seed=3), residual_vec_env(3, S2R, SPEC, seed=40)]

    whole = ConcatVecEnv(parts())
    ends = assert_steps_like_the_parts(whole, parts())
    assert all("pose" in info for info in whole.reset_infos)
    # 45 steps of 10 ms: the paper envs end at 20 and 40 steps, the s2r envs at 30.
    assert ends.tolist() == [2, 2, 1, 1, 1]
    names = [scenario.name for scenario in whole.get_attr("scenario")]
    assert names == ["paper"] * 2 + ["randomized_s2r"] * 3


def test_seed_gives_env_i_seed_plus_i_across_the_parts() -> None:
    whole = ConcatVecEnv([residual_part(2, PAPER, seed=0), residual_part(3, S2R, seed=0)])
    assert list(whole.seed(100)) == [100, 101, 102, 103, 104]
    # The parts built alone with those seeds give the same episodes.
    assert_steps_like_the_parts(
        whole, [residual_part(2, PAPER, seed=100), residual_part(3, S2R, seed=102)], steps=5
    )


@pytest.mark.parametrize("native", [True, False])
def test_training_envs_of_a_mixture_are_seeded_seed_plus_i(native: bool) -> None:
    mixture = [(3, S2R), (1, {"scenario": "randomized", "duration": 0.2})]
    venv = make_training_envs(PAPER, SPEC, 6, seed=10, native=native, mixture=mixture)
    assert isinstance(venv, ConcatVecEnv) and [part.num_envs for part in venv.venvs] == [2, 3, 1]
    # The seeds promised: env i gets 10 + i, so the groups start at 10, 12 and 15.
    by_hand = [residual_part(2, PAPER, 10), residual_part(3, S2R, 12), residual_part(1, mixture[1][1], 15)]
    if native:
        assert assert_steps_like_the_parts(venv, by_hand).all()
    else:  # the DummyVecEnv parts keep the physical info entries: compare the transitions only
        obs = venv.reset()
        assert_bitwise_equal(obs, np.concatenate([part.reset() for part in by_hand]), "reset observations")
        for t, actions in enumerate(fixed_actions(45, 6, SPEC.action_size)):
            out, expected = venv.step(actions), step_parts(by_hand, actions)
            for k in range(3):
                assert_bitwise_equal(out[k], np.concatenate([e[k] for e in expected]), f"step {t} output {k}")
    names = [scenario.name for scenario in venv.get_attr("scenario")]
    assert names == ["paper"] * 2 + ["randomized_s2r"] * 3 + ["randomized"]


def test_without_a_mixture_the_training_envs_are_unchanged() -> None:
    venv = make_training_envs(PAPER, SPEC, 3, seed=1)
    assert type(venv) is VecMonitor and type(venv.venv) is ResidualVecEnv
    assert list(venv.seed(1)) == [1, 2, 3]


def test_a_mixture_that_leaves_the_main_env_no_env_is_refused() -> None:
    with pytest.raises(ValueError, match=r"leaves none of num_envs=3 to the main env"):
        make_training_envs(PAPER, SPEC, 3, seed=0, mixture=[(2, S2R), (1, S2R)])
    with pytest.raises(ValueError, match=r"at least one env in each group"):
        make_training_envs(PAPER, SPEC, 3, seed=0, mixture=[(0, S2R)])


def dummy_part(scenarios: list[str]) -> DummyVecEnv:
    return DummyVecEnv([lambda s=s: Monitor(gym.make(mecanum_gym.ENV_ID, scenario=s)) for s in scenarios])


def test_attributes_and_methods_are_routed_by_index() -> None:
    whole = ConcatVecEnv(
        [dummy_part(["paper", "square"]), dummy_part(["slippery", "nominal", "heavy_payload"])]
    )
    names = ["paper", "square", "slippery", "nominal", "heavy_payload"]
    assert [s.name for s in whole.get_attr("scenario")] == names
    assert [s.name for s in whole.get_attr("scenario", [4, 0, 2])] == ["heavy_payload", "paper", "slippery"]
    assert [s.name for s in whole.get_attr("scenario", 3)] == ["nominal"]
    whole.set_attr("marker", "x", [1, 3])
    assert whole.get_attr("marker", [1, 3]) == ["x", "x"]
    assert not hasattr(whole.venvs[0].envs[0], "marker") and not hasattr(whole.venvs[1].envs[0], "marker")
    answers = whole.env_method("get_wrapper_attr", "scenario", indices=[2, 1])
    assert [s.name for s in answers] == ["slippery", "square"]
    assert whole.env_is_wrapped(Monitor) == [True] * 5
    assert whole.env_is_wrapped(gym.wrappers.TimeAwareObservation, [0, 4]) == [False, False]
    assert whole.has_attr("scenario") and not whole.has_attr("no_such_attribute")
    for bad in (5, [0, -1]):
        with pytest.raises(ValueError, match="out of range for 5 envs"):
            whole.get_attr("scenario", bad)
    with pytest.raises(ValueError, match="expected 5 actions"):
        whole.step_async(np.zeros((4, 4), np.float32))
    whole.set_options([{"k": i} for i in range(5)])
    assert whole.venvs[0]._options == [{"k": 0}, {"k": 1}] and whole.venvs[1]._options[2] == {"k": 4}
    with pytest.raises(ValueError, match="expected 5 option dicts"):
        whole.set_options([{}, {}])
    whole.set_options({"k": 9})
    assert [o for part in whole.venvs for o in part._options] == [{"k": 9}] * 5
    whole.close()


@pytest.mark.parametrize(
    ("second", "what"),
    [
        (ResidualSpec(base="smc", observe_base=False), "observation_space"),
        (ResidualSpec(base="smc", observe_base=True, history=2, reference_shift=0.01), "action_space"),
    ],
)
def test_parts_with_other_spaces_are_refused(second: ResidualSpec, what: str) -> None:
    first = residual_part(1, PAPER, seed=0)
    other = VecMonitor(residual_vec_env(1, PAPER, second, seed=0, physical_info=False))
    with pytest.raises(ValueError, match=rf"part 1's {what} .* differs from part 0's"):
        ConcatVecEnv([first, other])
    with pytest.raises(ValueError, match="at least one VecEnv"):
        ConcatVecEnv([])


def s2r_config(**changes: Any) -> dict[str, Any]:
    """The shipped residual PPO config on randomized_s2r, as plain data, with ``changes``."""
    values = yaml.safe_load((CONFIGS / "residual_ppo_s2r.yaml").read_text())
    values.update(changes)
    return values


@pytest.mark.parametrize(
    ("mixture", "message"),
    [
        ({"n_envs": 1, "env": {"scenario": "paper"}}, r"^mixture must be a list of groups"),
        ("paper", r"^mixture must be a list of groups"),
        ([3], r"^mixture\[0\]: mixture group must be a mapping, got 3"),
        (
            [{"n_envs": 1, "env": {}}, {"n_envs": 0, "env": {}}],
            r"^mixture\[1\]: mixture\.n_envs must be a whole number >= 1",
        ),
        ([{"n_envs": 1.5, "env": {}}], r"^mixture\[0\]: mixture\.n_envs must be a whole number"),
        ([{"n_envs": 1}], r"^mixture\[0\]: mixture group is missing \['env'\]"),
        ([{"env": {}}], r"^mixture\[0\]: mixture group is missing \['n_envs'\]"),
        (
            [{"n_envs": 1, "env": {}, "scenario": "paper"}],
            r"^mixture\[0\]: unknown mixture group key\(s\) \['scenario'\]",
        ),
        ([{"n_envs": 1, "env": "paper"}], r"^mixture\[0\]: mixture\.env must be a mapping"),
        ([{"n_envs": 1, "env": {"scenario": "moon"}}], r"^mixture\[0\]: unknown scenario 'moon'"),
        ([{"n_envs": 1, "env": {"scenario": "paper", "gravity": 1}}], r"^mixture\[0\]: .*gravity"),
        (
            [{"n_envs": 20, "env": {}}, {"n_envs": 12, "env": {}}],
            r"^mixture takes 32 of the n_envs=32 training envs and leaves none to env",
        ),
    ],
)
def test_a_bad_mixture_is_refused_before_any_env_is_built(
    mixture: Any,
    message: str,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    def no_env(*args: Any, **kwargs: Any) -> None:
        raise AssertionError("an env was built")

    monkeypatch.setattr(MecanumTrackEnv, "__init__", no_env)
    monkeypatch.setattr(MecanumTrackVectorEnv, "__init__", no_env)
    with pytest.raises(ValueError, match=message):
        TrainConfig.from_dict(s2r_config(mixture=mixture))
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(s2r_config(mixture=mixture)))
    out = tmp_path / "never"
    assert main(["--config", str(path), "--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert re.match(rf"mecanum-train: error: .*bad\.yaml: {message.lstrip('^')}", error), error
    assert not out.exists()


def test_a_scenario_file_in_a_mixture_group_is_read_into_it(tmp_path: Path) -> None:
    (tmp_path / "slow.yaml").write_text("base: paper\ntorque_limit: 12.5\n")
    path = tmp_path / "with_file.yaml"
    group = {"n_envs": 1, "env": {"scenario": "slow.yaml", "duration": 1.0}}
    path.write_text(yaml.safe_dump(s2r_config(mixture=[group])))
    config = load_config(path)
    assert config.mixture_groups == [
        (1, {"scenario": {"base": "paper", "torque_limit": 12.5}, "duration": 1.0})
    ]
    path.write_text(yaml.safe_dump(s2r_config(mixture=[group, {**group, "env": {"scenario": "gone.yaml"}}])))
    with pytest.raises(ValueError, match=r"with_file\.yaml: mixture\[1\]: no such scenario file.*gone\.yaml"):
        load_config(path)


def test_a_config_without_a_mixture_has_none() -> None:
    config = TrainConfig.from_dict(s2r_config())
    assert config.mixture == () and config.mixture_groups == []


def test_the_docs_example_is_a_valid_mixture() -> None:
    page = (DOCS / "residual-rl.md").read_text()
    blocks = [b for b in re.findall(r"^```yaml\n(.*?)^```$", page, re.M | re.S) if "mixture:" in b]
    assert len(blocks) == 1, "one YAML example of the mixture key"
    config = TrainConfig.from_dict(s2r_config(**yaml.safe_load(blocks[0])))
    assert config.n_envs - sum(n for n, _ in config.mixture_groups) >= 1
    assert {env["scenario"] for _, env in config.mixture_groups} == {"randomized"}


class FirstRollout(BaseCallback):
    """Records the training envs' scenarios and the first rollout of a PPO run."""

    def __init__(self) -> None:
        super().__init__()
        self.scenarios: list[str] = []
        self.rollout: dict[str, np.ndarray] = {}

    def _on_training_start(self) -> None:
        self.scenarios = [s.name for s in self.training_env.get_attr("scenario")]

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        if not self.rollout:
            buffer = self.model.rollout_buffer  # type: ignore[attr-defined]
            names = ("observations", "actions", "rewards", "episode_starts", "values", "log_probs")
            self.rollout = {name: getattr(buffer, name).copy() for name in names}


def tiny_mixture_run(out: Path, seed: int) -> tuple[Any, FirstRollout]:
    """A residual PPO run of two rollouts on randomized_s2r (2 envs) and paper (1 env)."""
    values = s2r_config(
        timesteps=192, seed=seed, n_envs=3,
        env={"scenario": "randomized_s2r", "duration": 0.5},
        mixture=[{"n_envs": 1, "env": {"scenario": "paper", "duration": 0.3}}],
        evaluation={"every": 10_000, "episodes": 1, "env": {"scenario": "paper", "duration": 0.2}},
        checkpoint={"every": 10_000},
    )  # fmt: skip
    values["hyperparameters"].update(n_steps=32, batch_size=32, n_epochs=1, policy_kwargs={"net_arch": [8]})
    recorder = FirstRollout()
    model = train(TrainConfig.from_dict(values), out, progress_bar=False, callbacks=[recorder])
    return model, recorder


@pytest.mark.slow
def test_ppo_learns_on_a_mixture_through_train(tmp_path: Path) -> None:
    model, recorder = tiny_mixture_run(tmp_path / "a", seed=5)
    assert model.num_timesteps == 192
    assert recorder.scenarios == ["randomized_s2r", "randomized_s2r", "paper"]
    assert isinstance(model.env, VecNormalize) and isinstance(model.env.venv, ConcatVecEnv)
    assert model.env.obs_rms.mean.shape == (15 + 4 + 11 * 4,)
    # 192 steps of 3 envs: the paper env's episodes (30 steps) end twice, the s2r envs' (50) once each.
    assert sorted(episode["l"] for episode in model.ep_info_buffer) == [30, 30, 50, 50]
    assert (tmp_path / "a" / "final_model.zip").is_file()
    # Same seed and config: the same first rollout, bit for bit; another seed: another rollout.
    _, again = tiny_mixture_run(tmp_path / "b", seed=5)
    assert recorder.rollout.keys() == again.rollout.keys()
    for name, values in recorder.rollout.items():
        assert_bitwise_equal(again.rollout[name], values, f"first rollout {name}")
    _, other = tiny_mixture_run(tmp_path / "c", seed=6)
    assert not np.array_equal(other.rollout["observations"], recorder.rollout["observations"])
