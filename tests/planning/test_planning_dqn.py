"""DQN planner: learns on a tiny field, is seeded, follows eq. (20), saves/loads safely; shipped model."""

import json
import shutil

import numpy as np
import pytest

from mcttool.planning.dqn import DEFAULT_MODEL, DQNPlanner, DQNSettings, epsilon_at_episode, train_dqn
from mcttool.planning.env import DepthPlanningEnv, Episode, HistoricalEpisodes, noisy_truth_factory
from mcttool.planning.evaluate import run_planner
from mcttool.planning.planners import OraclePlanner
from mcttool.planning.problem import PlanningSettings, SpeedField

TINY = PlanningSettings(z_min_m=40.0, z_max_m=100.0, episode_steps=6, start_depth_m=70.0)
FAST = DQNSettings(total_timesteps=3000, learning_starts=200, eps_decay=0.02, target_update_interval=100,
                   learning_rate=2e-3, seed=3, train_freq=2)


def tiny_field(seed=0, days=4.0):
    """Speed falls 0.03 m/s per 10 m, with a diurnal swing and noise: the best plan is 'go up'."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, days * 86400.0 + 1.0, 600.0)
    z = np.arange(0.0, 151.0, 5.0)
    v = (1.9 - 0.003 * z)[None, :] * (1 + 0.1 * np.sin(2 * np.pi * t / 86400.0))[:, None]
    return SpeedField(t, z, v + 0.02 * rng.standard_normal(v.shape), name=f"tiny {seed}")


def tiny_episodes():
    return HistoricalEpisodes([tiny_field()], TINY, forecaster_factory=noisy_truth_factory(0.02, 0))


@pytest.fixture(scope="module")
def trained():
    return train_dqn(TINY, FAST, episodes=tiny_episodes(), progress=False)


def _energy_on(planner_or_rng, starts):
    field = tiny_field(seed=9)  # a field not trained on
    factory = noisy_truth_factory(0.02, 0)
    fc = factory(field)
    total = 0.0
    for t0 in starts:
        ep = Episode(field, t0, fc)
        if isinstance(planner_or_rng, np.random.Generator):
            env = DepthPlanningEnv(HistoricalEpisodes([field], TINY, forecaster_factory=lambda f: fc), TINY,
                                   reward_scale_kwh=1.0, random_start_depth=False)
            env.reset(seed=0, options={"t0_s": t0})
            done = False
            while not done:
                _, r, done, _, _ = env.step(int(planner_or_rng.integers(3)))
                total += r
        else:
            total += run_planner(planner_or_rng, ep, TINY).net_kwh.sum()
    return total


@pytest.mark.slow
def test_short_training_beats_random_and_nears_the_oracle(trained):
    starts = [3600.0 * k for k in (0, 5, 11, 30, 47)]
    dqn = _energy_on(trained, starts)
    rand = np.mean([_energy_on(np.random.default_rng(s), starts) for s in range(3)])
    oracle = _energy_on(OraclePlanner(TINY), starts)
    assert dqn > rand
    # Captures most of the oracle's advantage over random play.
    assert (dqn - rand) / (oracle - rand) > 0.7


@pytest.mark.slow
def test_training_is_seeded(trained):
    again = train_dqn(TINY, FAST, episodes=tiny_episodes(), progress=False)
    for a, b in zip(trained.model.q_net.parameters(), again.model.q_net.parameters()):
        np.testing.assert_array_equal(a.detach().numpy(), b.detach().numpy())


@pytest.mark.slow
def test_epsilon_follows_eq_20(trained):
    n = trained.metadata["episodes_trained"]
    assert n == pytest.approx(FAST.total_timesteps / TINY.episode_steps, abs=1)
    assert trained.metadata["final_epsilon"] == pytest.approx(
        FAST.eps_min + (FAST.eps_max - FAST.eps_min) * np.exp(-FAST.eps_decay * n))
    assert trained.model.exploration_rate == pytest.approx(float(epsilon_at_episode(n, FAST)))
    assert float(epsilon_at_episode(0, FAST)) == FAST.eps_max


@pytest.mark.slow
def test_save_load_roundtrip_and_bad_files(trained, tmp_path):
    path = trained.save(tmp_path / "m.zip")
    loaded = DQNPlanner.load(path)
    field = tiny_field(seed=9)
    ep = Episode(field, 7200.0, noisy_truth_factory(0.02, 0)(field))
    np.testing.assert_array_equal(run_planner(loaded, ep, TINY).depths_m, run_planner(trained, ep, TINY).depths_m)

    with pytest.raises(FileNotFoundError, match="does not exist"):
        DQNPlanner.load(tmp_path / "missing.zip")
    shutil.copy(path, tmp_path / "nometa.zip")
    with pytest.raises(FileNotFoundError, match="no metadata"):
        DQNPlanner.load(tmp_path / "nometa.zip")

    corrupt = tmp_path / "corrupt.zip"
    corrupt.write_bytes(path.read_bytes()[: 2000])
    shutil.copy(path.with_suffix(".json"), corrupt.with_suffix(".json"))
    with pytest.raises(ValueError, match="corrupt|could not be loaded"):
        DQNPlanner.load(corrupt)

    other = tmp_path / "other.zip"
    shutil.copy(path, other)
    meta = json.loads(path.with_suffix(".json").read_text())
    meta["planning_settings"]["horizon_steps"] = 3
    other.with_suffix(".json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="another observation layout"):
        DQNPlanner.load(other)


def test_bad_dqn_settings_are_named():
    with pytest.raises(ValueError, match="gamma"):
        DQNSettings(gamma=1.0)
    with pytest.raises(ValueError, match="eps_min"):
        DQNSettings(eps_min=0.5, eps_max=0.1)
    with pytest.raises(ValueError, match="reward_mode"):
        DQNSettings(reward_mode="joy")


def test_shipped_default_model_and_its_metadata():
    from mcttool.planning.data import field_fingerprint, load_default_speed_fields, split_days

    planner = DQNPlanner.load(DEFAULT_MODEL)
    meta = planner.metadata
    assert meta["seed"] == DQNSettings().seed
    assert meta["dqn_settings"]["total_timesteps"] == DQNSettings().total_timesteps
    assert meta["dqn_settings"]["gamma"] == 0.5 and meta["dqn_settings"]["batch_size"] == 64
    assert {"stable_baselines3", "torch", "gymnasium", "mcttool"} <= set(meta["versions"])
    # The model was trained on exactly the shipped fields, on their training days.
    fields = load_default_speed_fields().values()
    shipped = {f.name: (field_fingerprint(f), list(split_days(f)[0])) for f in fields}
    assert {d["name"]: (d["sha256"], d["train_days"]) for d in meta["data"]["fields"]} == shipped
    assert meta["observation"] == DQNSettings().observation
    assert meta["dqn_settings"]["reward_mode"] == DQNSettings().reward_mode
    # Paper network: two hidden layers.
    linear = [m for m in planner.model.q_net.q_net if m.__class__.__name__ == "Linear"]
    assert len(linear) == 3


def test_forecaster_mismatch_names_what_changed():
    from mcttool.planning.data import forecaster_mismatch

    rec = [{"field": "low shear", "kind": "gp", "hyperparameters": {"l_depth_m": 30.0, "s_noise": 0.1}}]
    assert forecaster_mismatch(rec, rec) == []
    now = [{"field": "low shear", "kind": "gp", "hyperparameters": {"l_depth_m": 31.0, "s_noise": 0.1}}]
    assert forecaster_mismatch(rec, now) == ["field 'low shear': GP l_depth_m = 31 now, 30 at training"]
    other = [{"field": "low shear", "kind": "noisy_truth"}]
    assert "at training" in forecaster_mismatch(rec, other)[0]


def test_a_dqn_refuses_a_run_on_another_depth_grid():
    """The network's actions index the depth grid it was trained on: a turbine whose seabed
    allows only 40-175 m cannot use a 40-200 m model (named, not a forecast error mid-run)."""
    from mcttool import registry
    from mcttool.params import Params
    from mcttool.planning.problem import PlanningSettings

    make = registry.PLANNERS.get("dqn")
    assert make(PlanningSettings.from_params(Params())).settings.z_max_m == 200.0
    with pytest.raises(ValueError, match=r"z_max_m = 175.0 \(trained for 200.0\)"):
        make(PlanningSettings.from_params(Params(z_anchor=200.0)))


def test_training_leaves_nothing_in_the_temporary_directory(tmp_path, monkeypatch):
    # SB3's default logger made an empty SB3-<date> folder in the temporary directory per run
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    monkeypatch.delenv("SB3_LOGDIR", raising=False)
    quick = DQNSettings(total_timesteps=64, learning_starts=16, eps_decay=0.02,
                        target_update_interval=16, seed=1, train_freq=2)
    train_dqn(TINY, quick, episodes=tiny_episodes(), progress=False)
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith("SB3")] == []
