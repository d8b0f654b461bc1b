"""The policy a sil run flies: the one given, checked against the mission, or a cached training."""

from __future__ import annotations

import hashlib
import json
import time
from pathlib import Path
from typing import Any

__all__ = ["policy_for", "random_victims_policy_for"]


def random_victims_policy_for(mission: Any, cache_dir: Path, say: Any = print) -> Path:
    """The policy a `--victim` run flies when no `--policy` or `--searcher` is given: one
    trained over random victims on `mission`'s plan (what `companion train MISSION --victims
    random` trains, with its defaults), cached by the plan's model key and the settings, so a
    victim placed anywhere on the same plan reuses it."""
    from companion.search.model import plan_model_key
    from companion.search.training import (
        RandomVictimsConfig,
        save_random_policy,
        train_random_victims,
    )

    config = RandomVictimsConfig()
    key = hashlib.sha256(json.dumps(
        {"plan": plan_model_key(mission), "config": config.to_meta()}, sort_keys=True).encode()
    ).hexdigest()[:16]
    path = cache_dir / f"{mission.name}-random-victims-{key}.npz"
    if path.exists():
        say(f"sil: random-victims policy from the cache: {path}")
        return path
    say(f"sil: training a random-victims policy for {mission.name} "
        f"({config.episodes} episodes, once per plan) ...")
    t0 = time.perf_counter()
    policy = train_random_victims([mission], config)
    save_random_policy(policy, path)
    say(f"sil: trained in {time.perf_counter() - t0:.0f} s -> {path}")
    return path


def policy_for(mission: Any, policy_path: str | None, cache_dir: Path,
               say: Any = print) -> Path:
    """The policy to fly: the one given (checked against the mission) or a cached training
    (`companion.training.trainer.train` with the mission's settings).

    Raises `PolicyError` for a policy trained for another mission.
    """
    from companion.policy import load_policy, save_policy
    from companion.training.config import TrainConfig
    from companion.training.trainer import expectation_for, train

    expect = expectation_for(mission)
    if policy_path is not None:
        load_policy(policy_path, expect)
        return Path(policy_path)
    config = TrainConfig.from_mission(mission)
    # Keyed by the mission's parsed form, the training settings, the radio model version (the
    # RSS map it trains on) and the training code itself: a change to any of them trains again.
    import companion.training as training_pkg
    from rf_world.radio import MODEL_VERSION
    from sar_common.fingerprint import source_fingerprint

    trainer = source_fingerprint(Path(training_pkg.__file__).parent.glob("*.py"))
    key = hashlib.sha256(json.dumps({"mission": mission.sha256, "train": config.hyper(),
                                     "radio": MODEL_VERSION, "trainer": trainer},
                                    sort_keys=True).encode())
    cached = cache_dir / f"{mission.name}-{key.hexdigest()[:16]}.npz"
    if cached.is_file():
        try:
            load_policy(cached, expect)
            say(f"policy: {cached} (cached for mission {mission.name} "
                f"sha256 {mission.sha256[:12]})")
            return cached
        except Exception as exc:  # noqa: BLE001 - a damaged cache is retrained
            say(f"policy cache {cached} unusable ({exc}); training again")
    say(f"training a policy for {mission.name}: {config.episodes} episodes "
        f"(cached in {cache_dir}) ...")
    t0 = time.perf_counter()
    result = train(config, mission)
    cache_dir.mkdir(parents=True, exist_ok=True)
    save_policy(cached, result.policy)
    say(f"trained in {time.perf_counter() - t0:.1f} s: {cached}")
    return cached
