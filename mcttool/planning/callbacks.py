"""stable-baselines3 callbacks of the DQN planner: eq. (20) exploration and a progress bar."""

from __future__ import annotations

import sys

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from mcttool.planning.dqn import DQNSettings, epsilon_at_episode


class EpisodeEpsilonDecay(BaseCallback):
    """Set SB3's exploration rate from the episode count with eq. (20), not SB3's linear schedule.

    SB3 calls ``model.exploration_schedule(progress)`` after every environment step, right after
    the callbacks; this callback counts finished episodes and installs a schedule that returns
    eq. (20) of that count.
    """

    def __init__(self, settings: DQNSettings):
        super().__init__(verbose=0)
        self.dqn_settings = settings
        self.n_episodes = 0
        self.epsilon_history: list[float] = []

    def _epsilon(self, _progress_remaining: float) -> float:
        return float(epsilon_at_episode(self.n_episodes, self.dqn_settings))

    def _on_training_start(self) -> None:
        self.model.exploration_schedule = self._epsilon
        self.model.exploration_rate = self._epsilon(1.0)

    def _on_step(self) -> bool:
        dones = self.locals.get("dones")
        if dones is not None:
            finished = int(np.sum(dones))
            if finished:
                self.n_episodes += finished
                self.epsilon_history.append(self._epsilon(0.0))
        return True


class TqdmProgress(BaseCallback):
    """A tqdm progress bar on stderr (SB3's own needs ``rich``)."""

    def __init__(self, total: int, enabled: bool = True):
        super().__init__(verbose=0)
        self.total = int(total)
        self.enabled = enabled
        self.bar = None

    def _on_training_start(self) -> None:
        if self.enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=self.total, desc="plan train", unit="step", file=sys.stderr,
                            mininterval=1.0)

    def _on_step(self) -> bool:
        if self.bar is not None:
            self.bar.update(1)
        return True

    def _on_training_end(self) -> None:
        if self.bar is not None:
            self.bar.close()
