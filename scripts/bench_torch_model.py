#!/usr/bin/env python3
"""One step of src/learning/model_learner.rs (the structured dynamics model's
multi-step loss, eqs. 17, 18 and 20, and Adam) in eager PyTorch: a numerical
agreement check against the candle model learner and a speed side-by-side.

usage: bench_torch_model.py --export DIR [DIR ...] [--threads 1 2] [--seconds 5]
           [--out results/bench_torch_model.csv]

DIR is what `mbrl model-export --hidden 128,128 --batch B --out DIR` writes:
model.safetensors and model_after.safetensors (the dynamics network under
`dynamics`, before and after candle's step), batch.safetensors (states
[T+1, B, P], actions [T, B, A]) and model_step.json (layout, losses, candle's
steps/s by thread count).

1. Agreement: the loss before any update from the exported weights and batch,
   within 1e-5 * max(1, |candle|); after one Adam step (lr 1e-4, no clipping),
   within 1e-4 (a gradient component near 0 that rounds to the other sign
   moves its weight 2 lr apart), and the weights' largest gap. tanh/ELU go
   through torch_learner.py's ports of src/nets/fast_math.rs, as the candle CPU
   build rounds; the group layer norm is group_mlp.rs's (mean, then the mean
   of the centred squares).
2. Speed: the whole step (the T-step open loop, the loss, one backward, Adam),
   3 warm-up steps, then at least --seconds and 2 steps, per --threads count,
   with torch's own tanh and ELU. The batch is the same every step on both
   sides; candle's loop converts its f64 rows to tensors each step, as the
   learner does, where this one starts from tensors. Candle's rate is
   model_step.json's for that thread count.
"""
import argparse
import csv
import json
import os
import sys
import time

import numpy as np
import torch
import torch.nn.functional as F
from safetensors.numpy import load_file

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from torch_learner import Adam, Nets  # noqa: E402  (the learner's ports: fast tanh/ELU, Adam)

LN_EPS = 1e-5  # group_mlp.rs
AFTER_TOLERANCE = 1e-4


def load(d):
    with open(os.path.join(d, "model_step.json")) as f:
        meta = json.load(f)
    weights = {k: torch.from_numpy(v) for k, v in load_file(os.path.join(d, "model.safetensors")).items()}
    after = {k: torch.from_numpy(v) for k, v in load_file(os.path.join(d, "model_after.safetensors")).items()}
    batch = {k: torch.from_numpy(v).float() for k, v in load_file(os.path.join(d, "batch.safetensors")).items()}
    return meta, weights, after, batch


class Dynamics:
    """dynamics.rs over group_mlp.rs: one MLP per proprioceptive group in a few batched matmuls."""

    def __init__(self, meta, weights, exact):
        self.nets, lay = Nets(exact), meta["layout"]
        self.groups = [range(a, b) for a, b in lay["groups"]]
        self.angles, self.velocities, self.dt = lay["angles"], lay["velocities"], lay["dt"]
        self.hidden = meta["hidden"]
        names = ["groups.0.weight", "groups.0.bias", "groups.0.norm.weight", "groups.0.norm.bias"]
        names += [f"groups.{i}.{w}" for i in range(1, len(self.hidden) + 1) for w in ("weight", "bias")]
        self.names = names
        self.p = {n: weights[f"dynamics.{n}"].clone().requires_grad_(True) for n in names}
        self.mean, self.std, self.rate = (weights[f"dynamics.scales.{k}"].float().unsqueeze(0) for k in ("mean", "std", "rate"))

    def params(self):
        return [self.p[n] for n in self.names]

    def layer_norm(self, h, w, b):
        mean = h.mean(-1, keepdim=True)
        centred = h - mean
        var = centred.square().mean(-1, keepdim=True)
        return centred / (var + LN_EPS).sqrt() * w + b

    def step(self, s, a):
        p, g = self.p, len(self.groups)
        x = torch.cat([(s - self.mean) / self.std, a], 1)
        h = F.linear(x, p["groups.0.weight"], p["groups.0.bias"]).reshape(x.shape[0], g, self.hidden[0])
        h = self.nets.tanh(self.layer_norm(h, p["groups.0.norm.weight"], p["groups.0.norm.bias"])).transpose(0, 1)
        last = len(self.hidden)
        for i in range(1, last + 1):
            h = h @ p[f"groups.{i}.weight"] + p[f"groups.{i}.bias"]
            if i < last:
                h = self.nets.elu(h)
        nxt = [None] * g
        for k, r in enumerate(self.groups):
            if k != self.angles:
                nxt[k] = s[:, r.start:r.stop] + h[k, :, :len(r)] * self.rate[:, r.start:r.stop] * self.dt
        qa, qv = self.groups[self.angles], self.groups[self.velocities]
        corr = h[self.angles, :, :len(qa)] * self.rate[:, qa.start:qa.stop]
        nxt[self.angles] = s[:, qa.start:qa.stop] + (corr + nxt[self.velocities]) * self.dt
        return torch.cat(nxt, 1)

    def loss(self, states, actions):
        """eq. 20: the open loop from states[0] under the actions, errors in units of std."""
        s, total = states[0], 0.0
        for t in range(actions.shape[0]):
            s = self.step(s, actions[t])
            total = total + ((s - states[t + 1]) / self.std).square().mean()
        return total / actions.shape[0]


class ModelLearner:
    def __init__(self, meta, weights, exact=False):
        self.net = Dynamics(meta, weights, exact)
        ps = self.net.params()
        self.opt = Adam(ps, [torch.zeros_like(x) for x in ps], [torch.zeros_like(x) for x in ps], meta["learning_rate"], float("inf"))

    def step(self, states, actions):
        loss = self.net.loss(states, actions)
        loss.backward()
        self.opt.step()
        return loss


def check(meta, weights, after, batch):
    learner = ModelLearner(meta, weights, exact=True)
    states, actions = batch["states"], batch["actions"]
    with torch.no_grad():
        before = learner.net.loss(states, actions).item()
    learner.step(states, actions)
    with torch.no_grad():
        then = learner.net.loss(states, actions).item()
    gap = max(float((learner.net.p[n].detach() - after[f"dynamics.{n}"]).abs().max()) for n in learner.net.names)
    rows = [("loss", meta["loss"], before, 1e-5), ("loss after one step", meta["loss_after_one_step"], then, AFTER_TOLERANCE)]
    out = [(k, r, t, abs(t - r), abs(t - r) <= tol * max(1.0, abs(r))) for k, r, t, tol in rows]
    return all(o[-1] for o in out), out, gap


def steps_per_s(meta, weights, batch, threads, seconds):
    torch.set_num_threads(threads)
    learner = ModelLearner(meta, weights)
    states, actions = batch["states"], batch["actions"]
    for _ in range(3):
        learner.step(states, actions)
    start, steps = time.perf_counter(), 0
    while steps < 2 or time.perf_counter() - start < seconds:
        learner.step(states, actions)
        steps += 1
    return steps / (time.perf_counter() - start)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--export", nargs="+", metavar="DIR", required=True)
    ap.add_argument("--threads", nargs="+", type=int, default=[1, 2])
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--out", default="results/bench_torch_model.csv")
    args = ap.parse_args()
    rows, all_ok = [], True
    for d in args.export:
        meta, weights, after, batch = load(d)
        widths = "-".join(str(h) for h in meta["hidden"])
        ok, checks, gap = check(meta, weights, after, batch)
        all_ok &= ok
        print(f"\n### {d} (model {widths}, batch {meta['batch']}): candle vs PyTorch\n")
        print("| loss | candle | PyTorch | abs diff | ok |\n| --- | ---: | ---: | ---: | --- |")
        for k, r, t, diff, good in checks:
            print(f"| {k} | {r:.9g} | {t:.9g} | {diff:.3g} | {'yes' if good else '**NO**'} |")
        print(f"weights after one step, largest |PyTorch − candle|: {gap:.3g} (lr {meta['learning_rate']:g})")
        for k in args.threads:
            rate = steps_per_s(meta, weights, batch, k, args.seconds)
            candle = meta["rust_steps_per_s"].get(str(k))
            rows.append({"model": widths, "batch": meta["batch"], "threads": k,
                         "candle_steps_per_s": "" if candle is None else f"{candle:.3f}", "torch_steps_per_s": f"{rate:.3f}",
                         "ratio": "" if candle is None else f"{candle / rate:.3f}", "losses_agree": str(ok).lower()})
            print(f"model {widths} batch {meta['batch']} threads {k}: PyTorch {rate:.3f} steps/s, candle {candle}", flush=True)
    print("\n| model | batch | threads | candle steps/s | PyTorch steps/s | candle/PyTorch | losses agree |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | --- |")
    for r in rows:
        print("| " + " | ".join(str(v) for v in r.values()) + " |")
    if args.out:
        os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
        with open(args.out, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
            w.writeheader()
            w.writerows(rows)
        print(f"\nwrote {args.out}")
    if not all_ok:
        print("\nFAILED: the model learner's losses disagree with candle's")
    return 0 if all_ok else 1


if __name__ == "__main__":
    sys.exit(main())
