"""The planner's data: the shipped default fields, their training / held-out split, forecasters.

The default profile set is the two Florida Current sections (``summer``, ``winter``; 56 days
each, days 0-40 for training, 40-56 held out, as their attributes state).

Every field is split by whole days into training days (the DQN and the GP learn on them) and
held-out days (evaluation only). A field that states its split in its ``train_days`` and
``held_out_days`` attributes is split that way; the separable 30-day fields (no such attributes)
use days 0-20 for training and day 21 to the end as held out (:data:`TRAIN_DAYS`,
:data:`EVAL_DAYS`; the field ends 10 min before day 30, so the last whole held-out 24 h run
starts on day 28).
Training episodes end ``horizon_steps * T_p`` before the first held-out day, so not even the
forecast horizon of a training step reaches into the held-out days.
"""

from __future__ import annotations

import hashlib
import inspect
from pathlib import Path
from typing import Callable

import numpy as np

from mcttool.planning.forecast import CachedForecaster, NoisyTruthForecaster, PersistenceForecaster
from mcttool.planning.problem import PlanningSettings, SpeedField

SHEARS = ("low", "high")
# The profile set the planners are trained and evaluated on (names of load_default_field): the
# Florida Current sections, whose best depth moves through the water column. The separable
# "low"/"high" fields stay loadable by name for comparison.
DEFAULT_PROFILES = ("summer", "winter")
PROFILE_LABELS = {"low": "low shear", "high": "high shear"}
SECONDS_PER_DAY = 86400.0
TRAIN_DAYS = (0, 21)  # [first, last) day index used for training, fields without a stated split
EVAL_DAYS = tuple(range(21, 29))  # held-out 24 h runs from 00:00 (the field ends 10 min before day 30)
FORECASTERS = ("noisy_truth", "persistence", "gp")


def split_days(speed_field: SpeedField) -> tuple[tuple[float, float], tuple[float, float]]:
    """([first, last) training days, [first, last) held-out days) of a field (see the module)."""
    attrs = speed_field.attrs
    if "train_days" in attrs and "held_out_days" in attrs:
        train = tuple(float(x) for x in np.ravel(attrs["train_days"]))
        held = tuple(float(x) for x in np.ravel(attrs["held_out_days"]))
        return (train[0], train[1]), (held[0], held[1])
    end_day = float(np.ceil(speed_field.times_s[-1] / SECONDS_PER_DAY - 1e-9))
    return (float(TRAIN_DAYS[0]), float(TRAIN_DAYS[1])), (float(EVAL_DAYS[0]), end_day)


def held_out_days(speed_field: SpeedField, hours: float = 24.0) -> list[int]:
    """Held-out days of a field on which a run of ``hours`` from 00:00 fits in the field."""
    _, (a, b) = split_days(speed_field)
    end = float(speed_field.times_s[-1])
    return [d for d in range(int(np.ceil(a)), int(np.floor(b)))
            if d * SECONDS_PER_DAY + hours * 3600.0 <= end + 1e-6]


def speed_field_from_current_field(current_field, name: str) -> SpeedField:
    """A :class:`SpeedField` of a ``CurrentField`` carrying the time of day of its first sample."""
    sf = SpeedField.from_current_field(current_field, name=name)
    t0 = np.datetime64(current_field.ds["time"].values[0], "s")
    day = t0.astype("datetime64[D]")
    offset = float((t0 - day) / np.timedelta64(1, "s"))
    attrs = dict(sf.attrs)
    attrs["clock_offset_s"] = offset
    attrs["start_time"] = str(t0)
    return SpeedField(sf.times_s, sf.depths, sf.speed, name=name, attrs=attrs,
                      direction=sf.direction)


def load_default_speed_fields(profiles=DEFAULT_PROFILES) -> dict[str, SpeedField]:
    """The shipped default fields as SpeedFields, keyed by profile name (:data:`DEFAULT_PROFILES`)."""
    from mcttool.ocean import load_default_field

    return {p: speed_field_from_current_field(load_default_field(p), name=PROFILE_LABELS.get(p, p))
            for p in profiles}


def field_fingerprint(speed_field: SpeedField) -> str:
    """SHA-256 of a field's axes and speeds (to record exactly which data trained a model)."""
    h = hashlib.sha256()
    for arr in (speed_field.times_s, speed_field.depths, np.round(speed_field.speed, 6)):
        h.update(np.ascontiguousarray(arr, dtype=np.float64).tobytes())
    return h.hexdigest()


def training_window(settings: PlanningSettings, days=TRAIN_DAYS) -> tuple[float, float]:
    """Time span of training episodes, s: the training days less the forecast horizon at the end."""
    a, b = days
    return a * SECONDS_PER_DAY, b * SECONDS_PER_DAY - settings.horizon_steps * settings.t_p_s


def make_forecaster_factory(kind: str = "noisy_truth", noise_fraction: float = 0.05,
                            seed: int = 0) -> Callable:
    """Factory ``field -> forecaster`` for ``kind`` in {"noisy_truth", "persistence", "gp"}.

    ``"gp"`` fits :class:`mcttool.ocean.gp.SpatioTemporalGP` when that module exists; otherwise it
    raises a RuntimeError that says so.
    """
    if kind == "noisy_truth":
        return lambda f: CachedForecaster(NoisyTruthForecaster(f, noise_fraction, seed))
    if kind == "persistence":
        return lambda f: CachedForecaster(PersistenceForecaster(f))
    if kind == "gp":
        from mcttool.planning.gp_adapter import gp_forecaster_factory

        return gp_forecaster_factory(seed=seed)  # each field's GP fits on its training days
    raise ValueError(f"forecaster {kind!r} is not one of {FORECASTERS}")


def default_training_episodes(settings: PlanningSettings = PlanningSettings(),
                              forecaster: str = "noisy_truth", noise_fraction: float = 0.05,
                              seed: int = 0, fields: dict[str, SpeedField] | None = None):
    """Historical episodes on the training days of the shipped default fields."""
    from mcttool.planning.env import HistoricalEpisodes

    fields = fields or load_default_speed_fields()
    windows = [training_window(settings, split_days(f)[0]) for f in fields.values()]
    return HistoricalEpisodes(list(fields.values()), settings, windows=windows,
                              forecaster_factory=make_forecaster_factory(forecaster, noise_fraction, seed))


def describe_forecasters(episodes) -> list[dict]:
    """What each field's forecaster is (for a GP: its fitted hyperparameters), for metadata.

    A trained DQN depends on the forecasts it saw; recording the GP's hyperparameters lets
    :func:`forecaster_mismatch` tell when the ocean GP now fits differently than at training.
    """
    out = []
    for f, fc in zip(getattr(episodes, "fields", []), getattr(episodes, "forecasters", [])):
        inner = getattr(fc, "inner", fc)
        entry = {"field": f.name, "kind": getattr(inner, "name", type(inner).__name__)}
        gp = getattr(inner, "gp", None)
        if gp is not None and hasattr(gp, "fit_info"):
            entry["hyperparameters"] = {k: float(v) for k, v in gp.fit_info.get("hyperparameters", {}).items()}
            source = inspect.getsourcefile(type(gp))
            if source:
                entry["gp_source_sha256"] = hashlib.sha256(Path(source).read_bytes()).hexdigest()
        out.append(entry)
    return out


def forecaster_mismatch(recorded: list[dict], current: list[dict], rtol: float = 1e-6) -> list[str]:
    """Differences between the forecasters a model was trained with and the current ones."""
    problems = []
    by_field = {d["field"]: d for d in current}
    for rec in recorded:
        cur = by_field.get(rec["field"])
        if cur is None or cur.get("kind") != rec.get("kind"):
            problems.append(f"field {rec['field']!r}: forecaster {rec.get('kind')!r} at training, "
                            f"{None if cur is None else cur.get('kind')!r} now")
            continue
        a, b = rec.get("hyperparameters", {}), cur.get("hyperparameters", {})
        if set(a) != set(b):
            problems.append(f"field {rec['field']!r}: GP hyperparameter names differ from training")
            continue
        for k in a:
            if abs(a[k] - b[k]) > rtol * max(abs(a[k]), 1e-12):
                problems.append(f"field {rec['field']!r}: GP {k} = {b[k]:.6g} now, {a[k]:.6g} at training")
    return problems
