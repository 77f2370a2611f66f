"""Agents through the Gymnasium interface (issue 25): a random agent and the testbed's pinv controller
(``tasks.gym.ControllerPolicy`` on the main job's model: 60k iterations, seed 0) on
``xcsf_arm/Reach-v0``, every test of the arm's suite once, in the kinematic and the continuous plant;
the success rate of each, and the mean return (reward 1 per step within the radius).

    MUJOCO_GL=disable python scripts/gym_agents.py [--arms planar dm_control:reacher]
                                                   [--out docs/continuous/gym_agents.json]
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")
ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import gymnasium  # noqa: E402
import numpy as np  # noqa: E402

import tasks.gym  # noqa: E402,F401 - registers the environment
from tasks.gym import ENV_ID, ControllerPolicy  # noqa: E402
from tasks.training import train_arm_model  # noqa: E402
from xcsf._files import write_json  # noqa: E402


def episodes(env, act, reset=lambda: None) -> dict:
    reached, returns = 0, []
    for i in range(len(env.unwrapped.tests)):
        obs, _ = env.reset(seed=i, options={"test": i})
        reset()
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, info = env.step(act(obs))
            total += reward
            done = terminated or truncated
        reached += info["outcome"] == "reached"
        returns.append(total)
    n = len(env.unwrapped.tests)
    return {"tests": n, "reached": reached, "success_rate": reached / n, "mean_return": float(np.mean(returns))}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--arms", nargs="+", default=["planar", "dm_control:reacher"])
    p.add_argument("--iterations", type=int, default=60_000)
    p.add_argument("--out", default=str(ROOT / "docs" / "continuous" / "gym_agents.json"))
    a = p.parse_args(argv)
    rows = []
    for arm in a.arms:
        kwargs = {} if arm == "planar" else {"arm": arm}
        model = train_arm_model(a.iterations, 0, arm=gymnasium.make(ENV_ID, **kwargs).unwrapped.arm_spec
                                if arm != "planar" else None)
        for plant in ("kinematic", "continuous"):
            env = gymnasium.make(ENV_ID, plant=plant, **kwargs)
            env.action_space.seed(0)
            random_agent = episodes(env, lambda obs: env.action_space.sample())
            policy = ControllerPolicy(env, "pinv", model)
            pinv = episodes(env, policy, policy.reset)
            for agent, r in (("random", random_agent), ("pinv", pinv)):
                rows.append({"arm": arm, "plant": plant, "agent": agent, **r})
                print(f"| {arm} | {plant} | {agent} | {r['reached']}/{r['tests']} | {r['mean_return']:.1f} |",
                      flush=True)
    write_json(a.out, {"iterations": a.iterations, "rows": rows}, indent=1, make_folder=True)
    print(f"written: {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
