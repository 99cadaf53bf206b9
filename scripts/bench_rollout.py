"""MuJoCo's own `rollout` (Python bindings, multithreaded) over the scene,
initial state and control sequences `mbrl bench` wrote: prints physics
steps per second, the best of REPEATS repetitions of SECONDS each (default
3; the bench runs one per round, its rounds interleaved with its own
measurements). Run by `mbrl bench` in the virtual environment `make bench`
creates from the same mujoco wheel.

usage: bench_rollout.py MODEL.mjb STATE.f64 CONTROL.f64 NBATCH NSTEP NTHREAD SECONDS [REPEATS]
"""
import sys
import time

import mujoco
import numpy as np
from mujoco import rollout


def main(argv):
    mjb, state_path, control_path = argv[1:4]
    nbatch, nstep, nthread = (int(x) for x in argv[4:7])
    seconds = float(argv[7])
    repeats = int(argv[8]) if len(argv) > 8 else 3
    model = mujoco.MjModel.from_binary_path(mjb)
    nstate = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    initial = np.fromfile(state_path, dtype=np.float64).reshape(1, nstate)
    initial = np.repeat(initial, nbatch, axis=0)
    control = np.fromfile(control_path, dtype=np.float64).reshape(nbatch, nstep, model.nu)
    datas = [mujoco.MjData(model) for _ in range(nthread)]
    # Preallocated outputs: rollout writes every step's state, as a planner saves it.
    state = np.empty((nbatch, nstep, nstate))
    sensordata = np.empty((nbatch, nstep, model.nsensordata))
    best = 0.0
    with rollout.Rollout(nthread=nthread) as pool:
        # Warm-up (threads started, outputs paged in) on a few rows: a whole
        # call at S = 2000, H = 30 takes longer than a measurement.
        state.fill(0.0)
        sensordata.fill(0.0)
        k = min(nbatch, 8 * nthread)
        pool.rollout(model, datas, initial[:k], control[:k], state=state[:k], sensordata=sensordata[:k])
        for _ in range(repeats):
            start, calls = time.perf_counter(), 0
            while time.perf_counter() - start < seconds:
                pool.rollout(model, datas, initial, control, state=state, sensordata=sensordata)
                calls += 1
            best = max(best, calls * nbatch * nstep / (time.perf_counter() - start))
    print(f"{best:.1f}")


if __name__ == "__main__":
    main(sys.argv)
