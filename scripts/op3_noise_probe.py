"""How long the standing OP3 stays up under action noise alone.

Holds a fixed mean action (zeros: every joint target at 0, the policy head's
start; or the `stand` keyframe's targets) and adds Gaussian noise of std
sigma, in the agent's normalised units (1 is pi rad of position target), to
a group of joints at every 0.03 s control step, as a Gaussian policy or
proposal explores. The episode ends at the harness's fall condition (root
below 0.18 m, or its up axis more than 60 degrees from vertical). The reset
is the harness's: the `stand` keyframe with U(-0.05, 0.05) rad on each joint.

Prints a Markdown table: steps until the fall over N episodes (median, min,
max) per mean, joint group and sigma. `make op3-noise` runs it.
"""

import argparse

import mujoco
import numpy as np

SUBSTEPS = 6
FALLEN_HEIGHT = 0.18
FALLEN_UP_COS = 0.5
RESET_JOINT_NOISE = 0.05
GROUPS = {
    "all 20": list(range(20)),
    "head and arms (8)": list(range(0, 8)),
    "legs (12)": list(range(8, 20)),
    "hip pitch, knee, ankle pitch (6)": [10, 11, 12, 16, 17, 18],
}


def steps_up(model, data, rng, mean, sigma, joints, length):
    key = model.key("stand").id
    lo, hi = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    mask = np.zeros(model.nu)
    mask[joints] = 1.0
    mujoco.mj_resetDataKeyframe(model, data, key)
    data.qpos[7:] += rng.uniform(-RESET_JOINT_NOISE, RESET_JOINT_NOISE, model.nu)
    mujoco.mj_forward(model, data)
    for t in range(length):
        noise = np.pi * sigma * rng.standard_normal(model.nu) * mask
        data.ctrl[:] = np.clip(mean + noise, lo, hi)
        for _ in range(SUBSTEPS):
            mujoco.mj_step(model, data)
        _, x, y, _ = data.qpos[3:7]
        if data.qpos[2] < FALLEN_HEIGHT or 1.0 - 2.0 * (x * x + y * y) < FALLEN_UP_COS:
            return t + 1
    return length


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--xml", default="assets/op3/op3.xml")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--length", type=int, default=1000)
    parser.add_argument("--sigmas", type=float, nargs="+", default=[0.01, 0.02, 0.05, 0.1])
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    model = mujoco.MjModel.from_xml_path(args.xml)
    data = mujoco.MjData(model)
    means = {"zeros": np.zeros(model.nu), "stand keyframe": model.key("stand").ctrl.copy()}
    rng = np.random.default_rng(args.seed)
    print(f"steps up (of {args.length}) over {args.episodes} episodes: median (min-max)\n")
    print("| mean action | noisy joints | " + " | ".join(f"sigma {s:g}" for s in args.sigmas) + " |")
    print("|---|---|" + "---|" * len(args.sigmas))
    for mean_name, mean in means.items():
        for group, joints in GROUPS.items():
            cells = []
            for sigma in args.sigmas:
                up = [steps_up(model, data, rng, mean, sigma, joints, args.length) for _ in range(args.episodes)]
                cells.append(f"{int(np.median(up))} ({min(up)}-{max(up)})")
            print(f"| {mean_name} | {group} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
