#!/usr/bin/env python3
"""One learner step of src/learning/learner.rs (MPO+BC, distributional Retrace
critic, proposal BC) in eager PyTorch: a numerical agreement check against the
candle learner and a speed side-by-side.

usage: bench_torch.py --export DIR [DIR ...] [--threads 1 2] [--seconds 5] [--device cpu|cuda]
           [--candle MBRL] [--rounds 5] [--out results/bench_torch.csv] [--compile] [--library-math]
       bench_torch.py --self-test

DIR is what `mbrl learner-export --networks small|paper --batch B --out DIR` writes:
learner.safetensors (Learner::save_into) and learner_after.safetensors (after one
update), batch.safetensors (whole sequences and the E-step noise of two steps),
padded.safetensors (sequences padded after a short episode's end, and terminal
steps, with their noise), grads.safetensors (candle's gradients of the total loss,
before clipping), step.json (config, dims, losses, candle's steps/s by thread count).
The port itself is scripts/torch_learner.py.

1. Agreement, on the CPU, from candle's own weights, batch and noise, in three
   states: the initial learner on the whole batch and on the padded one, and the
   learner after candle's update (where the M-step's KLs are not 0).
   - Losses within 1e-5 * max(1, |candle|); the KLs after the update also within
     1e-3 of themselves.
   - Gradients, per tensor: ||PyTorch − candle|| <= 1e-4 ||candle|| (the α duals'
     1e-3: they are ε − KL).
   - Then PyTorch's own update from the initial weights: the losses after it
     within 1e-4 * max(1, |candle|).
   tanh/ELU go through a port of src/nets/fast_math.rs and the layer norm
   through candle's single-pass E[x^2] - mean^2, so rounding follows the candle
   CPU build (--library-math: torch's own, e.g. for a `cuda`-build export).
   Any disagreement: exit code 1 at the end, after the timing.
2. Speed: the whole step (forward, losses, one backward, four Adams each
   clipping by the global norm of its own gradients, target copy every
   target_period steps), fresh torch.randn noise per step, 3 warm-up steps,
   then at least --seconds and 2 steps, per --threads count. Unlike `mbrl
   bench`'s candle loop, the batch is the same every step and already on the
   device (the Rust bench samples replay and copies the batch in each step),
   and the Adams' bias-correction counters start at 0 (`.step` is ignored).
   With --candle MBRL, every round also times candle's step live (`MBRL
   learner-rate`, the loop step.json's rates come from), the two sides in
   turn and their order alternating from round to round; each round gives one
   ratio, and the row reports the median of --rounds of them with the lowest
   and highest. Without it (and on cuda rows), candle's rate is step.json's for
   that thread count (its key "cuda", if any). CUDA matmuls stay full f32 (no
   TF32).

Every parameter trains on both sides, the first dense layer and its layer
norm included (src/nets/layer_norm.rs: candle-nn's own fused layer norm has
no backward pass, so the Rust learner writes its own).

--self-test: ports of the Rust unit tests (retrace, two-hot, Adam, fast_math),
then a tiny fabricated export whose "rust" losses, gradients and update are this
script's own, run end to end: a wrong loss, gradient or KL fails; garbling the
padded steps changes nothing, and changing a real step's reward fails. It proves
the plumbing, not agreement with Rust: only a real export shows that.
"""
# Pinned in scripts/bench_torch.requirements.txt: torch==2.15.0 safetensors==0.8.0 numpy==2.4.6
import argparse
import csv
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
import torch
from safetensors.numpy import load_file, save_file

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from torch_learner import (DUALS, HIDDEN_OF, LOSSES, Adam, Learner, fast_exp, fast_tanh,  # noqa: E402
                           param_names, retrace, two_hot)


# ---- the export, the check, the timing ----
def load_export(d, meta=None):
    """The export in DIR: step.json, the initial tensors, the whole batch, and (where
    present) the padded batch, candle's weights after one update and its gradients."""
    if meta is None:
        with open(os.path.join(d, "step.json")) as f:
            meta = json.load(f)
    meta["dir"] = d
    # numpy's loader: the `.step` tensors are u32, which torch handles only in part.
    load = lambda name: {k: torch.from_numpy(v).float() for k, v in load_file(os.path.join(d, name)).items()
                         if v.dtype == np.float32} if os.path.exists(os.path.join(d, name)) else None
    return meta, {"tensors": load("learner.safetensors"), "batch": load("batch.safetensors"),
                  "padded": load("padded.safetensors"), "after": load("learner_after.safetensors"),
                  "grads": load("grads.safetensors")}


INIT_TOLERANCE = 1e-5
# After one update the tolerance is looser: Adam's first step moves each weight by about
# lr · sign(g), so a gradient component near 0 that rounds to the other sign on one side
# moves that weight 2 lr apart; the losses then differ by far more than rounding.
AFTER_TOLERANCE = 1e-4
# Per tensor, ||g_PyTorch − g_candle|| <= GRAD_TOLERANCE · ||g_candle||: both sides take
# the gradient of one f32 graph from the same weights, batch and noise, in other orders
# of summation (and the layer norm's backward written out by hand in candle).
GRAD_TOLERANCE = 1e-4
# The M-step's KLs after one update are differences of near-equal f32 means and stds
# (|μ − μ'| ~ lr), so each side's rounding of μ is a large part of μ − μ': they are
# compared relative to themselves at this tolerance, not against a floor of 1.
KL_TOLERANCE = 1e-3
# The α duals' gradients are (ε − KL) · softplus'(raw): where the KL is not 0 they carry
# its rounding, so they are held to the KLs' tolerance.
KL_GRADIENTS = ("duals.alpha_mean", "duals.alpha_cov")


def expected_value(expected, k):
    r = expected.get(k)
    return float(sum(r)) if isinstance(r, list) else r  # a per-dimension KL as its sum


def compare(expected, ours, tolerance, keys=LOSSES, relative=False):
    """Rows (name, candle, PyTorch, |diff|, ok) for `keys`: within tolerance · max(1,
    |candle|), or with `relative` within tolerance · |candle| of a candle value not 0
    (the KLs after an update, which a floor of 1 would leave unchecked)."""
    rows = []
    for k in keys:
        r = expected_value(expected, k)
        diff = None if r is None else abs(ours[k] - r)
        bound = None if r is None else tolerance * (abs(r) if relative else max(1.0, abs(r)))
        ok = diff is not None and diff <= bound and (r != 0.0 or not relative)
        rows.append((f"{k}, relative" if relative else k, r, ours[k], diff, ok))
    return rows


def gradient_rows(learner, grads, prefix):
    """[(tensor, relative gap, ok)] of the gradients left by a backward pass against
    candle's `prefix.<name>`; the gradients are cleared after."""
    rows = []
    for name, p in learner.trained().items():
        theirs = grads.get(f"{prefix}.{name}")
        if p.grad is None or theirs is None:
            rows.append((name, None, False))
            continue
        g, ref = p.grad.double(), theirs.double()
        gap = float((g - ref).norm() / ref.norm()) if float(ref.norm()) > 0 else float(g.norm())
        rows.append((name, gap, gap <= (KL_TOLERANCE if name in KL_GRADIENTS else GRAD_TOLERANCE)))
        p.grad = None
    return rows


def check(meta, export, library_math):
    """Each state candle exported, recomputed from candle's own weights, batch and noise
    on the CPU: its losses (INIT_TOLERANCE) and, where exported, its gradients
    (GRAD_TOLERANCE): the initial learner on the whole batch and on the padded one, and
    the learner after candle's update (KLs not 0). Then PyTorch's own update from the
    initial weights: the losses after it (AFTER_TOLERANCE).
    Returns (all agree, loss rows, {state: gradient rows})."""
    tensors, batch, grads = export["tensors"], export["batch"], export["grads"]
    new = lambda ts: Learner(meta["config"], meta["dims"], ts, torch.device("cpu"), exact=not library_math)
    states = [("init", tensors, batch, "noise", "losses")]
    if export.get("padded") is not None:
        states.append(("padded", tensors, export["padded"], "noise", "losses_padded"))
    if export.get("after") is not None and "noise_after" in batch:
        states.append(("after", export["after"], batch, "noise_after", "losses_after_one_step"))
    loss_rows, grad_rows = [], {}
    for state, ts, data, noise, key in states:
        learner = new(ts)
        ours_t = learner.losses(data, data[noise])
        ours = {k: v.item() for k, v in ours_t.items()}
        label = "" if state == "init" else f" ({state})"
        rows = compare(meta.get(key, {}), ours, INIT_TOLERANCE)
        if state == "after":
            rows += compare(meta[key], ours, KL_TOLERANCE, keys=("kl_mean", "kl_cov"), relative=True)
        loss_rows += [(f"{k}{label}", *rest) for k, *rest in rows]
        if grads is not None:
            ours_t["total"].backward()
            grad_rows[state] = gradient_rows(learner, grads, state)
    if "losses_after_one_step" in meta and "noise_after" in batch:
        learner = new(tensors)
        learner.step({k: v for k, v in batch.items() if not k.startswith("noise")}, batch["noise"])
        with torch.no_grad():
            after = {k: v.item() for k, v in learner.losses(batch, batch["noise_after"]).items()}
        loss_rows += [(f"{k} (after PyTorch's own update)", *rest) for k, *rest in compare(meta["losses_after_one_step"], after, AFTER_TOLERANCE)]
    ok = all(r[-1] for r in loss_rows) and all(r[-1] for rows in grad_rows.values() for r in rows)
    return ok, loss_rows, grad_rows


def print_check(name, loss_rows, grad_rows):
    print(f"\n### {name}: losses, candle vs PyTorch (pass: |diff| <= {INIT_TOLERANCE:g} * max(1, |candle|) from candle's weights, "
          f"{AFTER_TOLERANCE:g} after PyTorch's own update; KLs {KL_TOLERANCE:g} * |candle|)\n")
    print("| loss | candle | PyTorch | abs diff | ok |\n| --- | ---: | ---: | ---: | --- |")
    for k, r, t, diff, good in loss_rows:
        fr, fd = ("missing", "") if r is None else (f"{r:.9g}", f"{diff:.3g}")
        print(f"| {k} | {fr} | {t:.9g} | {fd} | {'yes' if good else '**NO**'} |")
    if grad_rows:
        print(f"\ngradients, per tensor ||PyTorch − candle|| / ||candle|| (pass: <= {GRAD_TOLERANCE:g}; α duals {KL_TOLERANCE:g})\n")
        print("| state | tensors | largest gap | in | ok |\n| --- | ---: | ---: | --- | --- |")
        for state, rows in grad_rows.items():
            gap, name = max(((g if g is not None else math.inf), n) for n, g, _ in rows)
            print(f"| {state} | {len(rows)} | {gap:.3g} | {name} | {'yes' if all(r[-1] for r in rows) else '**NO**'} |")
    for k, r, *_, good in loss_rows:
        if not good:
            print(f"DISAGREES: {k}" + (" (not in step.json)" if r is None else ""))
    for state, rows in grad_rows.items():
        for n, g, good in rows:
            if not good:
                print(f"DISAGREES: gradient of {n} ({state})" + (" (missing)" if g is None else f": {g:.3g}"))


def steps_per_s(meta, tensors, batch, device, threads, seconds, compile_):
    torch.set_num_threads(threads)
    learner = Learner(meta["config"], meta["dims"], tensors, device)
    if compile_:
        learner.losses = torch.compile(learner.losses)
    # The whole batch, its all-ones mask left out: candle checks its mask on the host.
    data = {k: v.to(device) for k, v in batch.items() if not k.startswith("noise") and k != "mask"}
    shape = batch["noise"].shape
    sync = torch.cuda.synchronize if device.type == "cuda" else (lambda: None)
    for _ in range(3):
        learner.step(data, torch.randn(shape, device=device))
    sync()
    start, steps = time.perf_counter(), 0
    # Launches run ahead of a GPU: the host clock only decides when to stop, the
    # rate is read after a synchronise, so it counts every step's whole work.
    while steps < 2 or time.perf_counter() - start < seconds:
        learner.step(data, torch.randn(shape, device=device))
        steps += 1
    sync()
    return steps / (time.perf_counter() - start)


def candle_rate(candle, networks, batch, threads, seconds):
    """Candle's steps/s from `mbrl learner-rate`, run now, between PyTorch's timings."""
    cmd = [candle, "learner-rate", "--networks", networks, "--batch", str(batch), "--threads", str(threads),
           "--seconds", str(seconds)]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])["steps_per_s"]


def timed_rounds(args, meta, tensors, batch, b, threads, compile_):
    """Candle's and PyTorch's rates over args.rounds rounds. With --candle, each round
    times both, the order alternating, and the ratio is taken within the round: a
    slow spell of a shared machine then slows both sides of one ratio."""
    device = torch.device(args.device)
    rust = (meta.get("rust_steps_per_s") or {}).get(str(threads) if device.type == "cpu" else "cuda")
    live = args.candle and device.type == "cpu" and not compile_
    candles, torches = [], []
    for r in range(args.rounds):
        sides = [lambda: candles.append(candle_rate(args.candle, meta["networks"], b, threads, args.seconds) if live else rust),
                 lambda: torches.append(steps_per_s(meta, tensors, batch, device, threads, args.seconds, compile_))]
        for side in sides[::-1] if r % 2 else sides:
            side()
    ratios = [] if None in candles else [c / t for c, t in zip(candles, torches)]
    return candles, torches, ratios


def rate_row(meta, b, threads, label, candles, torches, ratios, ok):
    fmt = lambda x: f"{x:.3f}"  # noqa: E731
    row = {"networks": meta["networks"], "batch": b, "threads": threads, "device": label, "rounds": len(torches),
           "candle_steps_per_s": fmt(statistics.median(candles)) if ratios else "",
           "torch_steps_per_s": fmt(statistics.median(torches))}
    row.update({"ratio": fmt(statistics.median(ratios)), "ratio_min": fmt(min(ratios)), "ratio_max": fmt(max(ratios))}
               if ratios else {"ratio": "", "ratio_min": "", "ratio_max": ""})
    row["losses_agree"] = str(ok).lower()
    return row


CSV_FIELDS = ["networks", "batch", "threads", "device", "rounds", "candle_steps_per_s", "torch_steps_per_s", "ratio",
              "ratio_min", "ratio_max", "losses_agree"]


def run(args):
    all_ok, rows = True, []
    for d in args.export:
        meta, export = load_export(d)
        tensors, batch = export["tensors"], export["batch"]
        b = batch["rewards"].shape[0] // meta["config"]["sequence"]
        ok, loss_rows, grad_rows = check(meta, export, args.library_math)
        print_check(f"{d} ({meta['networks']}, batch {b})", loss_rows, grad_rows)
        all_ok &= ok
        for compile_ in [False, True] if args.compile else [False]:
            label = args.device + ("+compile" if compile_ else "")
            for k in args.threads:
                candles, torches, ratios = timed_rounds(args, meta, tensors, batch, b, k, compile_)
                rows.append(rate_row(meta, b, k, label, candles, torches, ratios, ok))
                each = ", ".join(f"{c:.2f}/{t:.2f}" for c, t in zip(candles, torches)) if ratios else ""
                print(f"{meta['networks']} batch {b} threads {k} {label}: PyTorch {rows[-1]['torch_steps_per_s']} steps/s"
                      + (f"; rounds candle/PyTorch {each}; ratio {rows[-1]['ratio']}" if ratios else ""), flush=True)
    print("\n| networks | batch | threads | device | rounds | candle steps/s | PyTorch steps/s | candle/PyTorch (median) "
          "| lowest | highest | losses agree |")
    print("| --- | ---: | ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: | --- |")
    for r in rows:
        print("| " + " | ".join(str(r[k]) or "n/a" for k in CSV_FIELDS) + " |")
    if args.out:
        os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
        with open(args.out, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=CSV_FIELDS)
            w.writeheader()
            w.writerows(rows)
        print(f"\nwrote {args.out}")
    if not all_ok:
        print("\nFAILED: some losses or gradients disagree with the Rust learner (see DISAGREES above)")
    return 0 if all_ok else 1


# ---- --self-test ----
def fabricate(d, cfg, dims, rng):
    """A tiny export initialised as the Rust does (uniform ±1/√in, norm 1/0, critic head
    ×0.1 with biases −(z − lo)/10, targets = online, raw duals, zero moments), with a
    whole batch and a padded one (a short episode's end, a terminal step); its "rust"
    losses, gradients and updated weights are this script's own."""
    u = lambda shape, bound: rng.uniform(-bound, bound, shape).astype(np.float32)
    lo, hi = cfg["value_range"]
    z = lo + (hi - lo) * np.arange(cfg["bins"]) / (cfg["bins"] - 1)
    sizes = {"policy": (dims["obs"], 2 * dims["actions"]), "critic": (dims["obs"] + dims["actions"], cfg["bins"]),
             "proposal": (dims["proprio"], 2 * dims["actions"])}
    t = {}
    for net, (width, out) in sizes.items():
        w = {}
        for i, h in enumerate(cfg[HIDDEN_OF[net]]):
            w[f"torso.{i}.weight"], w[f"torso.{i}.bias"] = u((h, width), width ** -0.5), u(h, width ** -0.5)
            if i == 0:
                w["torso.0.norm.weight"], w["torso.0.norm.bias"] = np.ones(h, np.float32), np.zeros(h, np.float32)
            width = h
        w["head.weight"] = u((out, width), (0.1 if net == "critic" else 1.0) * width ** -0.5)
        w["head.bias"] = (-(z - lo) / 10.0).astype(np.float32) if net == "critic" else u(out, width ** -0.5)
        for prefix in (net,) if net == "proposal" else (net, "target_" + net):
            t.update({f"{prefix}.{n}": x for n, x in w.items()})
        for i, n in enumerate(param_names(cfg[HIDDEN_OF[net]])):
            t[f"opt.{net}.m.{i}"], t[f"opt.{net}.v.{i}"] = np.zeros_like(w[n]), np.zeros_like(w[n])
    for i, k in enumerate(DUALS):
        init = cfg["init_temperature" if k == "eta" else "init_" + k]
        t[f"duals.{k}"] = np.array([math.log(math.expm1(init))], np.float32)  # mpo.rs raw_for
        t[f"opt.duals.m.{i}"], t[f"opt.duals.v.{i}"] = np.zeros(1, np.float32), np.zeros(1, np.float32)
    save_file(t, os.path.join(d, "learner.safetensors"))
    b, s, n = cfg["batch"], cfg["sequence"], cfg["action_samples"]
    noise = lambda: rng.standard_normal((n, b * (s + 1), dims["actions"])).astype(np.float32)
    fields = lambda: {"obs": u((b * (s + 1), dims["obs"]), 1.0), "actions": u((b * s, dims["actions"]), 1.0),
                      "rewards": u(b * s, 1.0) + 1.0, "behaviour_log_prob": u(b * s, 1.0) - 1.0}
    whole = dict(fields(), continues=np.ones(b * s, np.float32), mask=np.ones(b * s, np.float32), noise=noise(), noise_after=noise())
    # The first sequence: a 2-step episode ending in a terminal step, padded as replay.rs pads it.
    padded = dict(fields(), continues=(rng.uniform(size=b * s) > 0.2).astype(np.float32), mask=np.ones(b * s, np.float32), noise=noise())
    padded["mask"][2:s] = padded["continues"][1:s] = padded["rewards"][2:s] = padded["behaviour_log_prob"][2:s] = 0.0
    padded["actions"][2:s] = 0.0
    padded["obs"][3:s + 1] = padded["obs"][2]
    save_file(whole, os.path.join(d, "batch.safetensors"))
    save_file(padded, os.path.join(d, "padded.safetensors"))
    meta = {"networks": "tiny", "dims": dims, "config": cfg, "rust_steps_per_s": {}}
    export = load_export(d, meta)[1]
    learner, grads = Learner(cfg, dims, export["tensors"], torch.device("cpu"), exact=True), {}

    def record(state, data, noise_key, key):
        losses = learner.losses(data, data[noise_key])
        # KLs written as one-element lists: the loader takes a list (summed) or a number.
        meta[key] = {k: [v.item()] if k in ("kl_mean", "kl_cov") else v.item() for k, v in losses.items()}
        losses["total"].backward()
        for name, p in learner.trained().items():
            grads[f"{state}.{name}"], p.grad = p.grad.detach().clone().numpy(), None

    record("init", export["batch"], "noise", "losses")
    record("padded", export["padded"], "noise", "losses_padded")
    learner.step({k: v for k, v in export["batch"].items() if not k.startswith("noise")}, export["batch"]["noise"])
    save_file(learner.saved(), os.path.join(d, "learner_after.safetensors"))
    record("after", export["batch"], "noise_after", "losses_after_one_step")
    save_file(grads, os.path.join(d, "grads.safetensors"))
    with open(os.path.join(d, "step.json"), "w") as f:
        json.dump(meta, f)


def self_test():
    close = lambda a, b, tol: abs(a - b) < tol
    # retrace.rs retrace_matches_a_hand_computed_sequence_with_c_below_one
    f64 = lambda xs: torch.tensor([xs], dtype=torch.float64)
    g = retrace(f64([1.0, 2.0, 3.0]), f64([1.0] * 3), f64([10.0, 20.0, 30.0]), f64([11.0, 21.0, 31.0, 41.0]),
                f64([0.0, math.log(0.5), math.log(0.25)]), 0.5, 0.9)[0].tolist()
    g2 = 3.0 + 0.5 * 41.0
    g1 = 2.0 + 0.5 * (31.0 + 0.225 * (g2 - 30.0))
    g0 = 1.0 + 0.5 * (21.0 + 0.45 * (g1 - 20.0))
    assert all(close(x, y, 1e-12) for x, y in zip(g, [g0, g1, g2])), g
    # two_hot.rs: mass 1, mean G, at most two bins, clipping to the edges
    p = two_hot(torch.tensor([0.0, 1.0, 7.3, 150.0, 299.9, 300.0, -20.0, 1e6], dtype=torch.float64), 101, 0.0, 300.0)
    assert torch.allclose(p.sum(1), torch.ones(8), atol=1e-6) and ((p > 0).sum(1) <= 2).all()
    assert torch.allclose((p.double() * 3.0 * torch.arange(101)).sum(1)[:6], torch.tensor([0.0, 1.0, 7.3, 150.0, 299.9, 300.0], dtype=torch.float64), atol=1e-4)
    assert p[6, 0] == 1.0 and p[7, 100] == 1.0
    # optim.rs adam_descends_a_quadratic_and_clips_its_gradient
    x = torch.tensor([3.0, -2.0], requires_grad=True)
    opt = Adam([x], [torch.zeros(2)], [torch.zeros(2)], 0.1, 1.0)
    norms = []
    for _ in range(200):
        x.square().sum().backward()
        norms.append(opt.step().item())
    assert close(norms[0], math.sqrt(52.0), 1e-4) and (x.abs() < 0.05).all(), (norms[0], x)
    # activations.rs: the fast_math port against torch's tanh and ELU
    v = torch.linspace(-30, 30, 6001)
    assert (fast_tanh(v) - torch.tanh(v)).abs().max() < 1e-6 and ((fast_exp(v) - v.exp()) / v.exp()).abs().max() < 1e-6
    print("unit ports (retrace, two-hot, Adam, fast_math): ok")

    # End to end on a fabricated export whose "rust" losses are this script's own.
    cfg = {"policy_hidden": [16, 8], "critic_hidden": [16, 8], "proposal_hidden": [8], "batch": 3, "sequence": 4,
           "discount": 0.99, "retrace_lambda": 0.95, "bins": 11, "value_range": [0.0, 30.0], "action_samples": 5,
           "epsilon": 0.1, "epsilon_mean": 5e-3, "epsilon_cov": 1e-5, "init_temperature": 1.0, "init_alpha_mean": 1.0,
           "init_alpha_cov": 10.0, "mpo_weight": 1.0, "bc_weight": 0.5, "policy_lr": 3e-4, "critic_lr": 3e-4,
           "dual_lr": 1e-4, "proposal_lr": 1e-4, "target_period": 2, "max_grad_norm": 40.0}
    dims = {"obs": 6, "proprio": 4, "actions": 2}
    with tempfile.TemporaryDirectory() as d:
        fabricate(d, cfg, dims, np.random.default_rng(0))
        meta, export = load_export(d)
        tensors, batch = export["tensors"], export["batch"]
        ok, loss_rows, grad_rows = check(meta, export, library_math=False)
        assert ok and set(grad_rows) == {"init", "padded", "after"}, (loss_rows, grad_rows)
        assert len(loss_rows) == 4 * len(LOSSES) + 2
        # Library math agrees with the fast_math port within the tolerances on this tiny net.
        assert check(meta, export, library_math=True)[0]
        # The comparison catches a wrong loss, a wrong gradient and a wrong KL.
        bad = dict(meta, losses=dict(meta["losses"], critic=meta["losses"]["critic"] + 1e-3))
        assert not check(bad, export, False)[0]
        key = "padded.critic.head.bias"
        assert not check(meta, dict(export, grads=dict(export["grads"], **{key: export["grads"][key] * 1.001})), False)[0]
        kl = meta["losses_after_one_step"]["kl_cov"][0]
        assert kl != 0.0 and not check(dict(meta, losses_after_one_step=dict(meta["losses_after_one_step"], kl_cov=kl * 1.02)), export, False)[0]
        # Padding reaches no loss and no gradient: the padded steps' fields, and the
        # states after the last real one, changed, change nothing.
        garbled = {k: v.clone() for k, v in export["padded"].items()}
        s = cfg["sequence"]
        garbled["rewards"][2:s] = 5.0
        garbled["behaviour_log_prob"][2:s] = -7.0
        garbled["actions"][2:s] = 0.9
        garbled["obs"][3:s + 1] = 3.0
        assert check(meta, dict(export, padded=garbled), False)[0]
        # ... and the positive control: a real step's reward changed changes the losses.
        garbled["rewards"][1] += 1.0
        assert not check(meta, dict(export, padded=garbled), False)[0]
        # Every parameter moves; targets follow the online nets after target_period steps.
        lr = Learner(cfg, dims, tensors, torch.device("cpu"))
        data = {k: v for k, v in batch.items() if k != "noise"}
        for _ in range(2):
            lr.step(data, torch.randn(batch["noise"].shape))
        for net in ("policy", "critic", "proposal"):
            moved = {n: not torch.equal(p, tensors[f"{net}.{n}"]) for n, p in lr.p[net].items()}
            assert all(moved.values()), (net, moved)
        assert all(torch.equal(lr.p["policy"][n], lr.p["target_policy"][n]) for n in lr.p["policy"])
        assert all(lr.duals[k].item() != tensors[f"duals.{k}"].item() for k in DUALS)
        out = os.path.join(d, "bench_torch.csv")
        rc = run(argparse.Namespace(export=[d], threads=[1, 2], seconds=0.5, device="cpu", out=out,
                                    compile=False, library_math=False, candle=None, rounds=2))
        assert rc == 0 and open(out).readline().strip() == ",".join(CSV_FIELDS)
    print("\nself-test passed (plumbing and unit ports only: agreement with Rust needs a real export)")
    return 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--export", nargs="+", metavar="DIR")
    ap.add_argument("--threads", nargs="+", type=int, default=[1, 2])
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--candle", metavar="MBRL", help="the mbrl binary: time candle's step live in every round "
                    "(`mbrl learner-rate`), else take step.json's rate")
    ap.add_argument("--rounds", type=int, default=5, help="timing rounds per thread count; the ratio reported is "
                    "the median round's")
    ap.add_argument("--device", choices=["cpu", "cuda"], default="cpu")
    ap.add_argument("--out", default="results/bench_torch.csv")
    ap.add_argument("--compile", action="store_true", help="also time the losses under torch.compile (extra rows)")
    ap.add_argument("--library-math", action="store_true", help="check with torch's tanh/ELU/layer norm, not the candle-CPU ports")
    ap.add_argument("--self-test", action="store_true")
    args = ap.parse_args()
    if args.self_test:
        return self_test()
    if not args.export:
        ap.error("--export DIR is required (or --self-test)")
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
