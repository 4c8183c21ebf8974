"""Drive devlearn/Acroban-v0 with the paper's CPG as the policy and compare with the acroban oracle.

    python docs/examples/gym_cpg.py                       # the shipped example gait
    python docs/examples/gym_cpg.py --params best.json    # any gait: a JSON list or {"params": [...]}

The env's return (the sum of the forward-progress rewards) is the oracle's fitness for the same
gait; the script exits with status 1 if they differ by more than 1e-6 m. The oracle's settle check
(``settle_time``, a fall in progress at ``t_end``) is not part of an episode, so both run without it.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import gymnasium
import numpy as np

import devlearn.gym  # noqa: F401  (registers devlearn/Acroban-v0)
from devlearn.gym import CPGPolicy
from devlearn.joints import models_dir
from devlearn.registry import oracles


def episode(env, policy) -> tuple[float, dict]:
    """One episode of ``policy``; its return and the last info."""
    obs, info = env.reset(seed=0)
    ret = 0.0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs, info["time"]))
        ret += reward
        if terminated or truncated:
            return ret, info


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--params", type=Path, default=models_dir() / "acroban" / "gaits" / "walk.json")
    args = p.parse_args(argv)
    data = json.loads(args.params.read_text())
    x = np.asarray(data["params"] if isinstance(data, dict) else data, dtype=float)
    options = {"settle_time": 0.0, "threads": 1}
    env = gymnasium.make("devlearn/Acroban-v0", action_space="joint-range", **options)  # the targets to the bit
    ret, info = episode(env, CPGPolicy(env, x))
    record = oracles.get("acroban")(options).evaluate(x[None, :], [None])[0]
    diff = abs(ret - record.fitness)
    print(f"env: return {ret:.9f} m, status {info['status']}, {info['time']:.3f} s")
    print(f"oracle: fitness {record.fitness:.9f} m, status {record.status.value}, {record.sim_time:.3f} s")
    print(f"|difference| = {diff:.3g} m")
    return 0 if diff <= 1e-6 and info["status"] == record.status.value else 1


if __name__ == "__main__":
    raise SystemExit(main())
