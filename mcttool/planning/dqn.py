"""``DQNPlanner``: a stable-baselines3 DQN with the paper's settings, trained on historical fields.

Paper settings (paper §IV, ``paper-numbers.json``): two hidden layers, replay buffer 5e5, batch 64,
gamma = 0.5, epsilon-greedy from eps_max = 1 to eps_min = 0.01 with the per-episode exponential
decay of eq. (20), ``eps = eps_min + (eps_max - eps_min) exp(-d n_e)``, and a target network
hard-updated every ``target_update_interval`` steps. SB3's own epsilon schedule is linear in the
training progress, so :class:`mcttool.planning.callbacks.EpisodeEpsilonDecay` (a callback)
replaces it with eq. (20). stable-baselines3 and torch are imported only when a model is trained
or loaded, so that the ``mcttool`` command starts fast.

The observation is one of :data:`mcttool.planning.env.OBSERVATIONS` (``DQNSettings.observation``):
the paper's [x_k, v_c(k)], the forecast on the depths reachable within the horizon, or the
forecast profile and its uncertainty on every planning depth (the default; docs/theory/dqn.md
says why).

A saved planner is two files: the SB3 zip and a JSON of its training metadata (data fingerprints,
seed, settings, package versions, observation kind and layout). :meth:`DQNPlanner.load` refuses a zip whose
metadata is missing, whose zip is corrupt, or whose observation layout differs from the one the
current code builds.
"""

from __future__ import annotations

import dataclasses
import json
import math
import platform
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mcttool.planning.problem import REWARD_MODES, PlanningSettings, check_depth, depth_index, next_index

DATA_DIR = Path(__file__).resolve().parent.parent / "data" / "planner"
DEFAULT_MODEL = DATA_DIR / "dqn_default.zip"
METADATA_FORMAT = 1
# The observation kinds of mcttool.planning.env (repeated here so that settings validate without
# importing gymnasium; a test checks the two agree).
OBSERVATIONS = ("paper", "local", "profile")


@dataclass(frozen=True)
class DQNSettings:
    """Training settings of the DQN planner (defaults reproduce the shipped model).

    Attributes
    ----------
    total_timesteps : int
        Environment steps of training (planning steps, 1 h each).
    hidden : tuple of int
        Widths of the hidden layers (two layers, paper §IV).
    learning_rate : float
        Adam step size.
    buffer_size : int
        Replay buffer, transitions (5e5, paper).
    batch_size : int
        Mini-batch (64, paper).
    gamma : float
        Discount (0.5, paper).
    eps_max, eps_min : float
        Exploration limits of eq. (20) (1 and 0.01, paper).
    eps_decay : float
        d of eq. (20), per episode.
    target_update_interval : int
        Steps between hard target-network updates (b of Algorithm 1).
    learning_starts : int
        Steps of random play before learning.
    train_freq : int
        Environment steps per gradient step.
    reward_mode : str
        ``"energy"``, ``"regret"`` or ``"paper"`` (:class:`mcttool.planning.env.DepthPlanningEnv`).
    reward_scale_kwh : float
        Divisor of the energy and regret rewards, kWh.
    forecaster : str
        Forecaster the planner sees in training (``"noisy_truth"``, ``"persistence"``, ``"gp"``).
    noise_fraction : float
        Error of the noisy-truth forecaster at 1 h lead.
    seed : int
        Seed of the environment, the network initialisation and the exploration.
    torch_threads : int
        Torch intra-op threads (1: for this small network one thread is faster than two).
    observation : str
        Observation kind, one of :data:`mcttool.planning.env.OBSERVATIONS`.
    """

    total_timesteps: int = 60_000
    hidden: tuple[int, ...] = (64, 64)
    learning_rate: float = 1e-3
    buffer_size: int = 500_000
    batch_size: int = 64
    gamma: float = 0.5
    eps_max: float = 1.0
    eps_min: float = 0.01
    eps_decay: float = 3e-3
    target_update_interval: int = 500
    learning_starts: int = 1000
    train_freq: int = 4
    reward_mode: str = "regret"
    reward_scale_kwh: float = 100.0
    forecaster: str = "gp"
    noise_fraction: float = 0.05
    seed: int = 0
    torch_threads: int = 1
    observation: str = "profile"

    def __post_init__(self) -> None:
        ints = ("total_timesteps", "buffer_size", "batch_size", "target_update_interval", "train_freq",
                "torch_threads")
        for name in ints:
            if int(getattr(self, name)) < 1:
                raise ValueError(f"DQNSettings.{name} = {getattr(self, name)} must be >= 1")
        if self.learning_starts < 0:
            raise ValueError(f"DQNSettings.learning_starts = {self.learning_starts} must be >= 0")
        if len(self.hidden) < 1 or min(self.hidden) < 1:
            raise ValueError(f"DQNSettings.hidden = {self.hidden} needs >= 1 layer of width >= 1")
        if not 0.0 <= self.gamma < 1.0:
            raise ValueError(f"DQNSettings.gamma = {self.gamma} must be in [0, 1)")
        if not 0.0 <= self.eps_min <= self.eps_max <= 1.0:
            raise ValueError(f"need 0 <= eps_min ({self.eps_min}) <= eps_max ({self.eps_max}) <= 1")
        if not (math.isfinite(self.eps_decay) and self.eps_decay >= 0):
            raise ValueError(f"DQNSettings.eps_decay = {self.eps_decay} must be >= 0")
        if not (math.isfinite(self.learning_rate) and self.learning_rate > 0):
            raise ValueError(f"DQNSettings.learning_rate = {self.learning_rate} must be > 0")
        if self.reward_mode not in REWARD_MODES:
            raise ValueError(f"DQNSettings.reward_mode {self.reward_mode!r} is not one of {REWARD_MODES}")
        if self.observation not in OBSERVATIONS:
            raise ValueError(f"DQNSettings.observation {self.observation!r} is not one of {OBSERVATIONS}")


def epsilon_at_episode(n_episode, settings: DQNSettings):
    """Exploration rate of eq. (20) after ``n_episode`` finished episodes."""
    s = settings
    return s.eps_min + (s.eps_max - s.eps_min) * np.exp(-s.eps_decay * np.asarray(n_episode, dtype=float))


def package_versions() -> dict:
    """Versions of the packages a model depends on."""
    import gymnasium
    import stable_baselines3
    import torch

    import mcttool

    return {"mcttool": mcttool.__version__, "stable_baselines3": stable_baselines3.__version__,
            "torch": torch.__version__, "gymnasium": gymnasium.__version__, "numpy": np.__version__,
            "python": platform.python_version()}


def metadata_path(model_path: Path) -> Path:
    """The metadata JSON beside a model zip."""
    return Path(model_path).with_suffix(".json")


def check_model_files(path) -> None:
    """Raise FileNotFoundError unless the model zip ``path`` and its metadata JSON exist."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"DQN model {path} does not exist (train one with `mcttool plan train`)")
    if not metadata_path(path).is_file():
        raise FileNotFoundError(f"DQN model {path} has no metadata file {metadata_path(path)}")


class DQNPlanner:
    """A trained DQN as a :class:`mcttool.planning.planners.Planner`.

    Parameters
    ----------
    model : stable_baselines3.DQN
        The trained network.
    settings : PlanningSettings
        The planning problem it was trained for (sets the observation layout).
    metadata : dict
        Training metadata (see :func:`train_dqn`).
    observation : str
        Observation kind the network was trained on.
    """

    name = "dqn"

    def __init__(self, model, settings: PlanningSettings, metadata: dict | None = None,
                 observation: str = "local"):
        self.model = model
        self.settings = settings
        self.metadata = metadata or {}
        self.observation = observation
        self._clock_offset_s = 0.0

    #: Settings that fix the network's observation and actions: a run must plan with these.
    GRID_FIELDS = ("t_p_s", "dz_m", "grid_m", "z_min_m", "z_max_m", "horizon_steps")

    def check_settings(self, settings: PlanningSettings) -> None:
        """Raise ValueError when ``settings`` plan on another depth grid or clock than the
        network was trained for (its actions index that grid, its observation that horizon)."""
        differ = [f"{n} = {getattr(settings, n)!r} (trained for {getattr(self.settings, n)!r})"
                  for n in self.GRID_FIELDS if getattr(settings, n) != getattr(self.settings, n)]
        if differ:
            raise ValueError("the DQN model plans on another grid than this run: "
                             + ", ".join(differ) + "; train one for these settings with "
                             "`mcttool plan train` and name it as the scenario's model")

    def reset(self, episode) -> None:
        """Take the time of day of the episode's field."""
        self._clock_offset_s = float(episode.field.attrs.get("clock_offset_s", 0.0))

    def action(self, t_s: float, depth_m: float, forecast) -> int:
        """Greedy action of the Q-network (0 rise, 1 hold, 2 sink)."""
        from mcttool.planning.env import build_observation

        obs = build_observation(t_s, depth_m, forecast, self.settings, self._clock_offset_s,
                                self.observation)
        act, _ = self.model.predict(obs, deterministic=True)
        return int(act)

    def plan(self, t_s: float, depth_m: float, forecast) -> float:
        """Target depth for the next step, m."""
        z = check_depth(depth_m, self.settings)
        a = self.action(t_s, z, forecast)
        return float(self.settings.depths[int(next_index(depth_index(z, self.settings), a, self.settings))])

    # -- persistence ---------------------------------------------------------------------------
    def save(self, path) -> Path:
        """Write ``path`` (SB3 zip) and its metadata JSON beside it; returns the zip path."""
        path = Path(path)
        if path.suffix != ".zip":
            raise ValueError(f"model path {path} must end in .zip")
        from mcttool.planning.env import observation_names

        path.parent.mkdir(parents=True, exist_ok=True)
        # The episode-count schedule belongs to the training run; SB3 rebuilds its own on load.
        self.model.save(path, exclude=["exploration_schedule", "env", "replay_buffer"])
        meta = dict(self.metadata)
        meta["observation"] = self.observation
        meta["observation_names"] = observation_names(self.settings, self.observation)
        metadata_path(path).write_text(json.dumps(meta, indent=2, sort_keys=True) + "\n")
        return path

    @classmethod
    def load(cls, path=DEFAULT_MODEL) -> "DQNPlanner":
        """Load a saved planner, checking its files and observation layout.

        Raises
        ------
        FileNotFoundError
            The zip or its metadata JSON is missing.
        ValueError
            The zip is corrupt, the metadata unreadable, or the model was trained for another
            observation layout than the current code builds from its settings.
        """
        from stable_baselines3 import DQN

        from mcttool.planning.env import observation_names

        path = Path(path)
        meta_file = metadata_path(path)
        check_model_files(path)
        try:
            meta = json.loads(meta_file.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise ValueError(f"metadata {meta_file} is not valid JSON: {exc}") from exc
        if meta.get("format") != METADATA_FORMAT:
            raise ValueError(f"metadata {meta_file} has format {meta.get('format')!r}, expected {METADATA_FORMAT}")
        try:
            settings = PlanningSettings(**meta["planning_settings"])
        except (KeyError, TypeError) as exc:
            raise ValueError(f"metadata {meta_file} has no valid planning_settings: {exc}") from exc
        kind = meta.get("observation", "local")  # models saved before the kinds existed are "local"
        if kind not in OBSERVATIONS:
            raise ValueError(f"metadata {meta_file} has observation {kind!r}, not one of {OBSERVATIONS}")
        expected = observation_names(settings, kind)
        if meta.get("observation_names") != expected:
            raise ValueError(
                f"model {path} was trained for another observation layout "
                f"({len(meta.get('observation_names') or [])} entries) than this code builds "
                f"({len(expected)} entries of kind {kind!r} for horizon_steps={settings.horizon_steps})"
            )
        if not zipfile.is_zipfile(path):
            raise ValueError(f"DQN model {path} is not a valid zip file (corrupt or truncated)")
        try:
            model = DQN.load(path, device="cpu")
        except Exception as exc:  # SB3 raises many types on a damaged archive
            raise ValueError(f"DQN model {path} could not be loaded: {type(exc).__name__}: {exc}") from exc
        shape = tuple(model.observation_space.shape)
        if shape != (len(expected),):
            raise ValueError(
                f"model {path} expects observations of shape {shape}, the layout has {len(expected)} entries"
            )
        if int(model.action_space.n) != 3:
            raise ValueError(f"model {path} has {model.action_space.n} actions, expected 3 (rise, hold, sink)")
        return cls(model, settings, meta, observation=kind)


def default_episodes(settings: PlanningSettings, dqn: DQNSettings):
    """Episodes on the training days of the shipped default fields, and what they are (metadata)."""
    from mcttool.planning.data import (default_training_episodes, field_fingerprint, load_default_speed_fields,
                                       split_days, training_window)

    fields = load_default_speed_fields()
    episodes = default_training_episodes(settings, dqn.forecaster, dqn.noise_fraction, dqn.seed,
                                         fields=fields)
    description = {
        "source": "mcttool.ocean.load_default_field (the shipped default fields)",
        "fields": [{"name": f.name, "profile": key, "sha256": field_fingerprint(f),
                    "train_days": list(split_days(f)[0]),
                    "train_window_s": list(training_window(settings, split_days(f)[0]))}
                   for key, f in fields.items()],
    }
    return episodes, description


def build_model(env, dqn: DQNSettings):
    """The SB3 DQN of ``dqn``'s settings on ``env`` (hard target updates, Algorithm 1)."""
    from stable_baselines3 import DQN
    from stable_baselines3.common.logger import Logger

    model = DQN(
        "MlpPolicy", env,
        learning_rate=dqn.learning_rate,
        buffer_size=min(dqn.buffer_size, max(dqn.total_timesteps, 1)),
        learning_starts=dqn.learning_starts,
        batch_size=dqn.batch_size,
        gamma=dqn.gamma,
        train_freq=dqn.train_freq,
        target_update_interval=dqn.target_update_interval,
        tau=1.0,  # hard update (Algorithm 1)
        exploration_initial_eps=dqn.eps_max,
        exploration_final_eps=dqn.eps_min,
        policy_kwargs={"net_arch": list(dqn.hidden)},
        seed=dqn.seed,
        device="cpu",
        verbose=0,
    )
    # Without a logger of its own SB3 configures one at learn() that makes an empty
    # SB3-<date> folder in the temporary directory on every training; this one writes nothing.
    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


def training_metadata(settings: PlanningSettings, dqn: DQNSettings, data_description: dict | None,
                      forecasters: list, times: dict, n_episodes: int) -> dict:
    """The metadata JSON of a trained model (see :func:`train_dqn`)."""
    return {
        "format": METADATA_FORMAT,
        "seed": dqn.seed,
        "planning_settings": dataclasses.asdict(settings),
        "dqn_settings": {k: (list(v) if isinstance(v, tuple) else v) for k, v in dataclasses.asdict(dqn).items()},
        "data": data_description or {"source": "user-supplied episodes"},
        "versions": package_versions(),
        "forecasters": forecasters,
        "training_time_s": times["learn"],
        "setup_time_s": times["setup"],
        "episodes_trained": n_episodes,
        "final_epsilon": float(epsilon_at_episode(n_episodes, dqn)),
        "torch_threads": dqn.torch_threads,
        "note": "buffer_size is capped at total_timesteps (a larger buffer is never filled)",
    }


def train_dqn(settings: PlanningSettings = PlanningSettings(), dqn: DQNSettings = DQNSettings(),
              episodes=None, progress: bool = True, data_description: dict | None = None) -> DQNPlanner:
    """Train a DQN planner.

    Parameters
    ----------
    settings : PlanningSettings
        Planning problem.
    dqn : DQNSettings
        Training settings (seed and observation kind included).
    episodes : episode source or None
        Training episodes; None uses the training days of the shipped default fields with the
        forecaster of ``dqn``.
    progress : bool
        Show a progress bar on stderr.
    data_description : dict or None
        What the episodes are (stored in the metadata); filled in for the default data.

    Returns
    -------
    DQNPlanner
        With ``metadata`` holding the data, seed, settings, versions and training time.
    """
    import torch

    from mcttool.planning.callbacks import EpisodeEpsilonDecay, TqdmProgress
    from mcttool.planning.data import describe_forecasters
    from mcttool.planning.env import DepthPlanningEnv

    torch.set_num_threads(dqn.torch_threads)
    setup_start = time.perf_counter()
    if episodes is None:
        episodes, data_description = default_episodes(settings, dqn)
    env = DepthPlanningEnv(episodes, settings, reward_mode=dqn.reward_mode,
                           reward_scale_kwh=dqn.reward_scale_kwh, random_start_depth=True,
                           observation=dqn.observation)
    model = build_model(env, dqn)
    decay = EpisodeEpsilonDecay(dqn)
    start = time.perf_counter()
    model.learn(total_timesteps=dqn.total_timesteps,
                callback=[decay, TqdmProgress(dqn.total_timesteps, progress)])
    times = {"learn": time.perf_counter() - start, "setup": start - setup_start}
    meta = training_metadata(settings, dqn, data_description, describe_forecasters(episodes), times,
                             decay.n_episodes)
    return DQNPlanner(model, settings, meta, observation=dqn.observation)
