#!/usr/bin/env python3
"""One learner step of src/learning/learner.rs (MPO+BC, distributional Retrace
critic, proposal BC) in eager PyTorch: a numerical agreement check against the
candle learner and a speed side-by-side.

usage: bench_torch.py --export DIR [DIR ...] [--threads 1 2] [--seconds 5] [--device cpu|cuda]
           [--out results/bench_torch.csv] [--compile] [--library-math]
       bench_torch.py --self-test

DIR is what `mbrl learner-export --networks small|paper --batch B --out DIR` writes:
learner.safetensors (Learner::save_into), batch.safetensors (the batch and the
E-step noise the Rust step used), step.json (config, dims, first-step losses,
candle's steps/s by thread count).

1. Agreement: the first step's losses, before any update, from the exported
   weights, batch and noise, on the CPU, each within 1e-5 * max(1, |rust|).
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
   Candle's rate is step.json's for that thread count on cpu rows (its key
   "cuda", if any, on cuda rows). CUDA matmuls stay full f32 (no TF32).

Every parameter trains on both sides, the first dense layer and its layer
norm included (src/nets/layer_norm.rs: candle-nn's own fused layer norm has
no backward pass, so the Rust learner writes its own).

--self-test: ports of the Rust unit tests (retrace, two-hot, Adam, fast_math),
then a tiny fabricated export whose "rust" losses are this script's own, run
end to end. It proves the plumbing, not agreement with Rust: only a real
export shows that.
"""
# Pinned in scripts/bench_torch.requirements.txt: torch==2.15.0 safetensors==0.8.0 numpy==2.4.6
import argparse
import csv
import json
import math
import os
import struct
import sys
import tempfile
import time

import numpy as np
import torch
import torch.nn.functional as F
from safetensors.numpy import load_file, save_file

LOSSES = ["critic", "policy", "bc", "proposal_bc", "eta", "alpha", "total", "kl_mean", "kl_cov",
          "temperature", "alpha_mean", "alpha_cov", "q_mean", "kl_q_rel"]
NETS = ["policy", "target_policy", "critic", "target_critic", "proposal"]
HIDDEN_OF = {"policy": "policy_hidden", "target_policy": "policy_hidden", "critic": "critic_hidden",
             "target_critic": "critic_hidden", "proposal": "proposal_hidden"}
DUALS = ["eta", "alpha_mean", "alpha_cov"]  # ParamSet order in Learner::new
MIN_STD = 1e-4  # gaussian.rs
LN_EPS = 1e-5  # params.rs layer_norm

# ---- src/nets/fast_math.rs, op for op in f32 (used by the agreement check) ----
_f32 = lambda v: torch.tensor(v, dtype=torch.float32)
_LOG2E, _LN2_HI, _LN2_LO, _ROUND = _f32(math.log2(math.e)), _f32(0.693_145_75), _f32(1.428_606_8e-6), _f32(12_582_912.0)
_ROUND_BITS = struct.unpack("<i", struct.pack("<f", 12_582_912.0))[0]
_C = [_f32(1.0) / _f32(d) for d in (6.0, 24.0, 120.0, 720.0)]  # Rust folds 1.0 / 6.0 in f32


def fast_exp(x):
    x = x.clamp(-87.0, 88.0)
    k = x * _LOG2E + _ROUND
    n = k - _ROUND
    r = x - n * _LN2_HI - n * _LN2_LO
    p = 1.0 + r * (1.0 + r * (0.5 + r * (_C[0] + r * (_C[1] + r * (_C[2] + r * _C[3])))))
    ni = k.view(torch.int32) - _ROUND_BITS  # 2^n through the exponent bits
    return p * ((ni + 127) << 23).view(torch.float32)


def fast_tanh(x):
    t = fast_exp(-2.0 * x.abs())
    return torch.copysign((1.0 - t) / (1.0 + t), x)


# The ports' own arithmetic has no usable derivative (2^n goes through integer bits),
# so their backward passes are activations.rs's: from the output y, tanh' = 1 − y² and
# elu' = 1 where y > 0, else y + 1.
class _FastTanh(torch.autograd.Function):
    @staticmethod
    def forward(ctx, x):
        y = fast_tanh(x)
        ctx.save_for_backward(y)
        return y

    @staticmethod
    def backward(ctx, g):
        (y,) = ctx.saved_tensors
        return g * (1.0 - y * y)


class _FastElu(torch.autograd.Function):
    @staticmethod
    def forward(ctx, x):
        y = torch.where(x > 0, x, fast_exp(x) - 1.0)
        ctx.save_for_backward(y)
        return y

    @staticmethod
    def backward(ctx, g):
        (y,) = ctx.saved_tensors
        return torch.where(y > 0, g, g * (y + 1.0))


# ---- src/nets: mlp.rs, gaussian.rs, critic.rs ----
def param_names(hidden):
    """A ParamSet's names in creation order (= the Adam moments' order `.m.<i>`)."""
    names = ["torso.0.weight", "torso.0.bias", "torso.0.norm.weight", "torso.0.norm.bias"]
    for i in range(1, len(hidden)):
        names += [f"torso.{i}.weight", f"torso.{i}.bias"]
    return names + ["head.weight", "head.bias"]


def softplus(x):
    """gaussian.rs: relu(x) + log(1 + e^-|x|) (log of 1 + ..., not log1p)."""
    return x.relu() + ((-x.abs()).exp() + 1.0).log()


def positive(raw):
    """mpo.rs: softplus + 1e-8."""
    return softplus(raw) + 1e-8


def log_prob(x, mean, std):
    """gaussian.rs diag_gaussian_log_prob: summed over the last axis."""
    z = (x - mean) / std
    return (z.square() * -0.5 - std.log()).sum(-1) - 0.5 * x.shape[-1] * math.log(2.0 * math.pi)


class Nets:
    """Forward passes; `exact` picks the candle-CPU rounding (fast_math, single-pass layer norm)."""

    def __init__(self, exact):
        self.exact = exact

    def tanh(self, x):
        return _FastTanh.apply(x) if self.exact else torch.tanh(x)

    def elu(self, x):
        return _FastElu.apply(x) if self.exact else F.elu(x)

    def layer_norm(self, h, w, b):
        if not self.exact:
            return F.layer_norm(h, h.shape[-1:], w, b, LN_EPS)
        d = h.shape[-1]  # candle-nn ops.rs LayerNorm::cpu_fwd
        mean = h.sum(-1, keepdim=True) / d
        var = (h * h).sum(-1, keepdim=True) / d - mean * mean
        return (h - mean) * (var + LN_EPS).sqrt().reciprocal() * w + b

    def torso_head(self, p, x, hidden):
        """mlp.rs (dense, layer norm, tanh; then dense + ELU per further width) and the head."""
        h = self.layer_norm(F.linear(x, p["torso.0.weight"], p["torso.0.bias"]),
                            p["torso.0.norm.weight"], p["torso.0.norm.bias"])
        h = self.tanh(h)
        for i in range(1, len(hidden)):
            h = self.elu(F.linear(h, p[f"torso.{i}.weight"], p[f"torso.{i}.bias"]))
        return F.linear(h, p["head.weight"], p["head.bias"])

    def gaussian(self, p, obs, hidden, inputs, actions):
        """gaussian.rs forward: reads the first `inputs` columns; tanh mean, softplus std + 1e-4."""
        out = self.torso_head(p, obs[:, :inputs], hidden)
        return self.tanh(out[:, :actions]), softplus(out[:, actions:]) + MIN_STD


# ---- src/learning/retrace.rs and two_hot.rs, vectorised over the B sequences, in f64 ----
def retrace(rewards, continues, q, values, log_ratio, gamma, lam):
    """[B, T] targets; values [B, T+1]; all f64."""
    t_len = rewards.shape[1]
    c = lam * log_ratio.clamp(max=0.0).exp()
    out = [None] * t_len
    out[-1] = rewards[:, -1] + gamma * continues[:, -1] * values[:, t_len]
    for t in reversed(range(t_len - 1)):
        nxt = values[:, t + 1] + c[:, t + 1] * (out[t + 1] - q[:, t + 1])
        out[t] = rewards[:, t] + gamma * continues[:, t] * nxt
    return torch.stack(out, 1)


def two_hot(targets, bins, lo, hi):
    """[rows] f64 -> [rows, bins] f32, mass (z_{k+1} - G)/Δ on k and (G - z_k)/Δ on k+1."""
    delta = (hi - lo) / (bins - 1)
    pos = (targets.clamp(lo, hi) - lo) / delta
    k = pos.floor().clamp(max=bins - 2)
    upper = pos - k
    k = k.long().unsqueeze(1)
    probs = torch.zeros(targets.shape[0], bins, dtype=torch.float32, device=targets.device)
    probs.scatter_(1, k, (1.0 - upper).float().unsqueeze(1))
    return probs.scatter_(1, k + 1, upper.float().unsqueeze(1))


# ---- src/learning/optim.rs ----
class Adam:
    """No weight decay; gradients scaled by max/norm when their global norm exceeds max;
    update (m/c1) / (sqrt(v/c2) + eps). Parameters without a gradient stay (and add
    nothing to the norm). foreach ops, no host sync (the scale stays a tensor)."""

    def __init__(self, params, m, v, lr, max_norm):
        self.params, self.m, self.v, self.lr, self.max_norm, self.t = params, m, v, lr, max_norm, 0

    def step(self):
        live = [i for i, p in enumerate(self.params) if p.grad is not None]
        ps, ms, vs = ([xs[i] for i in live] for xs in (self.params, self.m, self.v))
        gs = [p.grad for p in ps]
        norm = torch.linalg.vector_norm(torch.stack(torch._foreach_norm(gs)))
        # max/norm when norm > max, else 1 (norm 0 gives inf, clamped to 1 too).
        torch._foreach_mul_(gs, (self.max_norm / norm).clamp(max=1.0))
        self.t += 1
        b1, b2 = 0.9, 0.999
        c1, c2 = 1.0 - b1 ** self.t, 1.0 - b2 ** self.t
        with torch.no_grad():
            torch._foreach_mul_(ms, b1)
            torch._foreach_add_(ms, gs, alpha=1.0 - b1)
            torch._foreach_mul_(vs, b2)
            torch._foreach_addcmul_(vs, gs, gs, value=1.0 - b2)
            den = torch._foreach_div(vs, c2)
            torch._foreach_sqrt_(den)
            torch._foreach_add_(den, 1e-8)
            upd = torch._foreach_div(ms, c1)
            torch._foreach_div_(upd, den)
            torch._foreach_add_(ps, upd, alpha=-self.lr)
        for p in ps:
            p.grad = None
        return norm


# ---- src/learning/learner.rs ----
class Learner:
    def __init__(self, cfg, dims, tensors, device, exact=False):
        self.cfg, self.nets = cfg, Nets(exact)
        self.o, self.proprio, self.a = dims["obs"], dims["proprio"], dims["actions"]
        self.hidden = {k: cfg[HIDDEN_OF[k]] for k in NETS}
        get = lambda key: tensors[key].to(device=device, dtype=torch.float32).clone()
        self.p = {k: {n: get(f"{k}.{n}") for n in param_names(self.hidden[k])} for k in NETS}
        self.duals = {k: get(f"duals.{k}") for k in DUALS}
        lo, hi = cfg["value_range"]
        bins = cfg["bins"]
        self.support = torch.tensor([lo + (hi - lo) * k / (bins - 1) for k in range(bins)],
                                    dtype=torch.float64).float().to(device)
        self.opts = []
        for name, lr in [("critic", "critic_lr"), ("policy", "policy_lr"), ("duals", "dual_lr"), ("proposal", "proposal_lr")]:
            params = list((self.duals if name == "duals" else self.p[name]).values())
            m = [get(f"opt.{name}.m.{i}") for i in range(len(params))]
            v = [get(f"opt.{name}.v.{i}") for i in range(len(params))]
            for i, (p, mi) in enumerate(zip(params, m)):
                assert p.shape == mi.shape, f"opt.{name}.m.{i} {tuple(mi.shape)} vs parameter {tuple(p.shape)}"
                p.requires_grad_(True)
            self.opts.append(Adam(params, m, v, cfg[lr], cfg["max_grad_norm"]))
        self.steps = 0

    def gaussian(self, net, obs):
        inputs = self.proprio if net == "proposal" else self.o
        return self.nets.gaussian(self.p[net], obs, self.hidden[net], inputs, self.a)

    def critic_logits(self, net, obs, actions):
        return self.nets.torso_head(self.p[net], torch.cat([obs, actions], 1), self.hidden[net])

    def q(self, net, obs, actions):
        """critic.rs mean: softmax over bins times the support, summed."""
        return (torch.softmax(self.critic_logits(net, obs, actions), -1) * self.support).sum(1)

    def losses(self, batch, noise):
        """Every term of Learner::step, as tensors (`total` is what is backpropagated)."""
        c, a = self.cfg, self.a
        t = c["sequence"]
        b = batch["rewards"].shape[0] // t
        n, m = c["action_samples"], b * (t + 1)
        obs, actions = batch["obs"], batch["actions"]
        first_t = lambda x: x.reshape(b, t + 1, -1)[:, :t].reshape(b * t, -1)  # states with a logged action
        obs_t = first_t(obs)

        with torch.no_grad():  # target networks: N samples per state from π', valued by Q'
            t_mean, t_std = self.gaussian("target_policy", obs)
            sampled = noise * t_std.unsqueeze(0) + t_mean.unsqueeze(0)  # [n, m, a], unclamped
            obs_rep = obs.unsqueeze(0).expand(n, m, self.o).reshape(n * m, self.o)
            in_range = sampled.reshape(n * m, a).clamp(-1.0, 1.0)  # the critic sees executed actions only
            q_sampled = self.q("target_critic", obs_rep, in_range).reshape(n, m).t()  # [m, n]
            values = q_sampled.mean(1)
            q_logged = self.q("target_critic", obs_t, actions)
            log_pi = log_prob(actions, first_t(t_mean), first_t(t_std))
            d = lambda x, w: x.double().reshape(b, w)
            log_ratio = d(log_pi - batch["behaviour_log_prob"], t)  # f32 difference, then f64
            g = retrace(d(batch["rewards"], t), d(batch["continues"], t), d(q_logged, t), d(values, t + 1),
                        log_ratio, c["discount"], c["retrace_lambda"])
            target_probs = two_hot(g.reshape(-1), c["bins"], *c["value_range"])

        logits = self.critic_logits("critic", obs_t, actions)
        critic_loss = -(target_probs * F.log_softmax(logits, -1)).sum(1).mean()

        # E-step (mpo.rs): temperature loss with gradient into η, weights without.
        eta = positive(self.duals["eta"])
        lse = torch.logsumexp(q_sampled / eta, 1).mean()
        eta_loss = (eta * c["epsilon"] + eta * (lse - math.log(n))).sum()
        weights = torch.softmax(q_sampled / eta.detach(), -1)  # [m, n], no gradient
        kl_q_rel = (weights * (weights * n).clamp(min=1e-30).log()).sum(-1).mean() / c["epsilon"]

        # M-step: decoupled mean (target std) and covariance (target mean), all T+1 states.
        mean, std = self.gaussian("policy", obs)
        lp_mean = log_prob(sampled, mean.unsqueeze(0), t_std.unsqueeze(0))
        lp_cov = log_prob(sampled, t_mean.unsqueeze(0), std.unsqueeze(0))
        weighted_ll = (weights.t() * (lp_mean + lp_cov)).sum(0).mean()
        kl_mean = ((mean - t_mean).square() / (t_std.square() * 2.0)).sum(-1).mean()
        ratio = t_std.square() / std.square()
        kl_cov = (((ratio - 1.0) - ratio.log()) * 0.5).sum(-1).mean()
        alpha_mean, alpha_cov = positive(self.duals["alpha_mean"]), positive(self.duals["alpha_cov"])
        policy_loss = (-weighted_ll + (alpha_mean.detach() * kl_mean).sum()) + (alpha_cov.detach() * kl_cov).sum()
        alpha_loss = (alpha_mean * (c["epsilon_mean"] - kl_mean.detach())
                      + alpha_cov * (c["epsilon_cov"] - kl_cov.detach())).sum()

        # BC on the logged actions (first T states): the policy and the proposal.
        bc_loss = -log_prob(actions, first_t(mean), first_t(std)).mean()
        p_mean, p_std = self.gaussian("proposal", obs_t)
        proposal_bc = -log_prob(actions, p_mean, p_std).mean()

        total = ((critic_loss + policy_loss * c["mpo_weight"]) + bc_loss * c["bc_weight"]) + ((eta_loss + alpha_loss) + proposal_bc)
        return {"critic": critic_loss, "policy": policy_loss, "bc": bc_loss, "proposal_bc": proposal_bc,
                "eta": eta_loss, "alpha": alpha_loss, "total": total, "kl_mean": kl_mean, "kl_cov": kl_cov,
                "temperature": eta, "alpha_mean": alpha_mean, "alpha_cov": alpha_cov,
                "q_mean": values.double().mean(), "kl_q_rel": kl_q_rel}

    def step(self, batch, noise):
        self.losses(batch, noise)["total"].backward()  # the four parts share no parameters
        for opt in self.opts:
            opt.step()
        self.steps += 1
        if self.steps % self.cfg["target_period"] == 0:
            with torch.no_grad():
                for src, dst in (("policy", "target_policy"), ("critic", "target_critic")):
                    for name, p in self.p[src].items():
                        self.p[dst][name].copy_(p)


# ---- the export, the check, the timing ----
def load_export(d, meta=None):
    if meta is None:
        with open(os.path.join(d, "step.json")) as f:
            meta = json.load(f)
    meta["dir"] = d
    # numpy's loader: the `.step` tensors are u32, which torch handles only in part.
    tensors = {k: torch.from_numpy(v) for k, v in load_file(os.path.join(d, "learner.safetensors")).items() if v.dtype == np.float32}
    batch = {k: torch.from_numpy(v).float() for k, v in load_file(os.path.join(d, "batch.safetensors")).items()}
    return meta, tensors, batch


# After one update the tolerance is looser: Adam's first step moves each weight by about
# lr · sign(g), so a gradient component near 0 that rounds to the other sign on one side
# moves that weight 2 lr apart; the losses then differ by far more than rounding.
AFTER_TOLERANCE = 1e-4


def compare(expected, ours, tolerance):
    rows = []
    for k in LOSSES:
        r = expected.get(k)
        r = float(sum(r)) if isinstance(r, list) else r  # a per-dimension KL as its sum
        diff = None if r is None else abs(ours[k] - r)
        rows.append((k, r, ours[k], diff, diff is not None and diff <= tolerance * max(1.0, abs(r))))
    return rows


def check(meta, tensors, batch, library_math):
    """The first step's losses on the CPU against the Rust values, and (where the export
    has them) the losses after one update on its second noise: (all agree, rows)."""
    learner = Learner(meta["config"], meta["dims"], tensors, torch.device("cpu"), exact=not library_math)
    with torch.no_grad():
        ours = {k: v.item() for k, v in learner.losses(batch, batch["noise"]).items()}
    rows = compare(meta["losses"], ours, 1e-5)
    if "losses_after_one_step" in meta and "noise_after" in batch:
        learner.step({k: v for k, v in batch.items() if not k.startswith("noise")}, batch["noise"])
        with torch.no_grad():
            after = {k: v.item() for k, v in learner.losses(batch, batch["noise_after"]).items()}
        rows += [(f"{k} (after one update)", *rest) for k, *rest in compare(meta["losses_after_one_step"], after, AFTER_TOLERANCE)]
        report_updated_weights(meta, learner, os.path.join(meta["dir"], "learner_after.safetensors"))
    return all(row[-1] for row in rows), rows


def report_updated_weights(meta, learner, path):
    """Where the export holds candle's weights after its update: the tensors furthest
    from PyTorch's (a diagnosis for a disagreement; an update moves a weight by ~lr)."""
    if not os.path.exists(path):
        return
    theirs = {k: torch.from_numpy(v) for k, v in load_file(path).items() if v.dtype == np.float32}
    ours = {f"{net}.{n}": p for net in NETS for n, p in learner.p[net].items()}
    ours.update({f"duals.{k}": v for k, v in learner.duals.items()})
    gaps = sorted(((float((p.detach() - theirs[k]).abs().max()), k) for k, p in ours.items() if k in theirs), reverse=True)
    print(f"weights after one update, largest |PyTorch − candle|: " + ", ".join(f"{k} {g:.2g}" for g, k in gaps[:3]))


def print_check(name, rows):
    print(f"\n### {name}: losses, candle vs PyTorch (pass: |diff| <= 1e-5 * max(1, |candle|) at init, {AFTER_TOLERANCE:g} after one update)\n")
    print("| loss | candle | PyTorch | abs diff | ok |\n| --- | ---: | ---: | ---: | --- |")
    for k, r, t, diff, good in rows:
        fr, fd = ("missing", "") if r is None else (f"{r:.9g}", f"{diff:.3g}")
        print(f"| {k} | {fr} | {t:.9g} | {fd} | {'yes' if good else '**NO**'} |")
    for k, r, *_, good in rows:
        if not good:
            print(f"DISAGREES: {k}" + (" (not in step.json)" if r is None else ""))


def steps_per_s(meta, tensors, batch, device, threads, seconds, compile_):
    torch.set_num_threads(threads)
    learner = Learner(meta["config"], meta["dims"], tensors, device)
    if compile_:
        learner.losses = torch.compile(learner.losses)
    data = {k: v.to(device) for k, v in batch.items() if not k.startswith("noise")}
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


def run(args):
    device = torch.device(args.device)
    all_ok, rows = True, []
    for d in args.export:
        meta, tensors, batch = load_export(d)
        b = batch["rewards"].shape[0] // meta["config"]["sequence"]
        ok, check_rows = check(meta, tensors, batch, args.library_math)
        print_check(f"{d} ({meta['networks']}, batch {b})", check_rows)
        all_ok &= ok
        rust = meta.get("rust_steps_per_s") or {}
        for compile_ in [False, True] if args.compile else [False]:
            label = args.device + ("+compile" if compile_ else "")
            for k in args.threads:
                rate = steps_per_s(meta, tensors, batch, device, k, args.seconds, compile_)
                candle = rust.get(str(k) if device.type == "cpu" else "cuda")
                rows.append({"networks": meta["networks"], "batch": b, "threads": k, "device": label,
                             "candle_steps_per_s": "" if candle is None else f"{candle:.3f}",
                             "torch_steps_per_s": f"{rate:.3f}",
                             "ratio": "" if candle is None else f"{candle / rate:.3f}",
                             "losses_agree": str(ok).lower()})
                print(f"{meta['networks']} batch {b} threads {k} {label}: {rate:.3f} steps/s", flush=True)
    print("\n| networks | batch | threads | device | candle steps/s | PyTorch steps/s | candle/PyTorch | losses agree |")
    print("| --- | ---: | ---: | --- | ---: | ---: | ---: | --- |")
    for r in rows:
        print("| " + " | ".join(str(r[k]) or "n/a" for k in r) + " |")
    if args.out:
        os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
        with open(args.out, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=["networks", "batch", "threads", "device", "candle_steps_per_s",
                                              "torch_steps_per_s", "ratio", "losses_agree"])
            w.writeheader()
            w.writerows(rows)
        print(f"\nwrote {args.out}")
    if not all_ok:
        print("\nFAILED: some losses disagree with the Rust learner (see DISAGREES above)")
    return 0 if all_ok else 1


# ---- --self-test ----
def fabricate(d, cfg, dims, rng):
    """A tiny export initialised as the Rust does (uniform ±1/√in, norm 1/0, critic head
    ×0.1 with biases −(z − lo)/10, targets = online, raw duals, zero moments); its
    "rust" losses are this script's own."""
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
        t[f"opt.{net}.step"] = np.zeros(2, np.uint32)
    for i, k in enumerate(DUALS):
        init = cfg["init_temperature" if k == "eta" else "init_" + k]
        t[f"duals.{k}"] = np.array([math.log(math.expm1(init))], np.float32)  # mpo.rs raw_for
        t[f"opt.duals.m.{i}"], t[f"opt.duals.v.{i}"] = np.zeros(1, np.float32), np.zeros(1, np.float32)
    t["opt.duals.step"] = np.zeros(2, np.uint32)
    save_file(t, os.path.join(d, "learner.safetensors"))
    b, s, n = cfg["batch"], cfg["sequence"], cfg["action_samples"]
    save_file({"obs": u((b * (s + 1), dims["obs"]), 1.0), "actions": u((b * s, dims["actions"]), 1.0),
               "rewards": u(b * s, 1.0) + 1.0, "continues": (rng.uniform(size=b * s) > 0.2).astype(np.float32),
               "behaviour_log_prob": u(b * s, 1.0) - 1.0,
               "noise": rng.standard_normal((n, b * (s + 1), dims["actions"])).astype(np.float32)},
              os.path.join(d, "batch.safetensors"))
    meta = {"networks": "tiny", "dims": dims, "config": cfg, "losses": {}, "rust_steps_per_s": {}}
    _, rows = check(meta, *load_export(d, meta)[1:], library_math=False)
    # KLs written as one-element lists: the loader takes a list (summed) or a number.
    meta["losses"] = {k: [v] if k in ("kl_mean", "kl_cov") else v for k, _, v, _, _ in rows}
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
        meta, tensors, batch = load_export(d)
        # Library math agrees with the fast_math port within the tolerance on this tiny net.
        assert check(meta, tensors, batch, library_math=True)[0]
        # The comparison catches a wrong loss.
        bad = dict(meta, losses=dict(meta["losses"], critic=meta["losses"]["critic"] + 1e-3))
        assert not check(bad, tensors, batch, False)[0]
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
                                    compile=False, library_math=False))
        assert rc == 0 and open(out).readline().strip() == "networks,batch,threads,device,candle_steps_per_s,torch_steps_per_s,ratio,losses_agree"
    print("\nself-test passed (plumbing and unit ports only: agreement with Rust needs a real export)")
    return 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--export", nargs="+", metavar="DIR")
    ap.add_argument("--threads", nargs="+", type=int, default=[1, 2])
    ap.add_argument("--seconds", type=float, default=5.0)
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
