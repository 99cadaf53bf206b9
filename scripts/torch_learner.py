"""The learner step of src/learning/learner.rs (MPO+BC, distributional Retrace critic,
proposal BC) ported to eager PyTorch, for scripts/bench_torch.py's agreement check and
timing (and scripts/bench_torch_model.py's Adam and activations): the networks
(src/nets), Retrace and two-hot, Adam with global-norm clipping, and the losses over a
batch whose padded steps (mask 0) reach no loss.
"""
import math
import struct

import torch
import torch.nn.functional as F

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
def retrace(rewards, continues, q, values, log_ratio, gamma, lam, mask=None):
    """[B, T] targets; values [B, T+1]; all f64. A padded step (mask 0) cuts the trace:
    its c is 0, so the last real step bootstraps from V' alone."""
    t_len = rewards.shape[1]
    c = lam * log_ratio.clamp(max=0.0).exp()
    if mask is not None:
        c = torch.where(mask == 0.0, torch.zeros_like(c), c)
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
def real_rows(mask, b, t):
    """replay.rs real_steps / real_states as two selectors: of the B·T steps those with
    mask 1, of the B·(T+1) states each sequence's first and each a real step reached.
    No mask, or no padding: both keep every row (as learner.rs skips the selection)."""
    if mask is None or bool((mask == 1.0).all()):
        keep = lambda x, dim=0: x
        return keep, keep
    real = mask == 1.0
    step_idx = real.nonzero().squeeze(1)
    state_real = torch.cat([torch.ones(b, 1, dtype=torch.bool, device=mask.device), real.reshape(b, t)], 1)
    state_idx = state_real.reshape(-1).nonzero().squeeze(1)
    return (lambda x, dim=0: x.index_select(dim, step_idx)), (lambda x, dim=0: x.index_select(dim, state_idx))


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
        self.opts = {}  # name -> Adam, in Learner::new's order
        for name, lr in [("critic", "critic_lr"), ("policy", "policy_lr"), ("duals", "dual_lr"), ("proposal", "proposal_lr")]:
            params = list((self.duals if name == "duals" else self.p[name]).values())
            m = [get(f"opt.{name}.m.{i}") for i in range(len(params))]
            v = [get(f"opt.{name}.v.{i}") for i in range(len(params))]
            for i, (p, mi) in enumerate(zip(params, m)):
                assert p.shape == mi.shape, f"opt.{name}.m.{i} {tuple(mi.shape)} vs parameter {tuple(p.shape)}"
                p.requires_grad_(True)
            self.opts[name] = Adam(params, m, v, cfg[lr], cfg["max_grad_norm"])
        self.steps = 0

    def trained(self):
        """Every parameter the step trains, by Learner::save_into's name."""
        named = {f"{net}.{n}": p for net in ("policy", "critic", "proposal") for n, p in self.p[net].items()}
        named.update({f"duals.{k}": v for k, v in self.duals.items()})
        return named

    def saved(self):
        """Every tensor under Learner::save_into's names (networks, targets, duals, Adam
        moments; not the step counters), as numpy arrays."""
        out = {f"{net}.{k}": p.detach().numpy() for net in NETS for k, p in self.p[net].items()}
        out.update({f"duals.{k}": v.detach().numpy() for k, v in self.duals.items()})
        for name, opt in self.opts.items():
            out.update({f"opt.{name}.{w}.{i}": x.numpy() for w, xs in (("m", opt.m), ("v", opt.v)) for i, x in enumerate(xs)})
        return out

    def gaussian(self, net, obs):
        inputs = self.proprio if net == "proposal" else self.o
        return self.nets.gaussian(self.p[net], obs, self.hidden[net], inputs, self.a)

    def critic_logits(self, net, obs, actions):
        return self.nets.torso_head(self.p[net], torch.cat([obs, actions], 1), self.hidden[net])

    def q(self, net, obs, actions):
        """critic.rs mean: softmax over bins times the support, summed."""
        return (torch.softmax(self.critic_logits(net, obs, actions), -1) * self.support).sum(1)

    def losses(self, batch, noise):
        """Every term of Learner::step, as tensors (`total` is what is backpropagated).
        A padded step (mask 0) reaches no loss: the losses average over the real steps
        and states alone (learner.rs Selection)."""
        c, a = self.cfg, self.a
        t = c["sequence"]
        b = batch["rewards"].shape[0] // t
        n, m = c["action_samples"], b * (t + 1)
        obs, actions = batch["obs"], batch["actions"]
        first_t = lambda x: x.reshape(b, t + 1, -1)[:, :t].reshape(b * t, -1)  # states with a logged action
        obs_t = first_t(obs)
        steps, states = real_rows(batch.get("mask"), b, t)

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
            mask = batch.get("mask")
            g = retrace(d(batch["rewards"], t), d(batch["continues"], t), d(q_logged, t), d(values, t + 1),
                        log_ratio, c["discount"], c["retrace_lambda"], None if mask is None else d(mask, t))
            target_probs = two_hot(g.reshape(-1), c["bins"], *c["value_range"])

        logits = self.critic_logits("critic", obs_t, actions)
        critic_loss = -steps((target_probs * F.log_softmax(logits, -1)).sum(1)).mean()

        # E-step (mpo.rs): temperature loss with gradient into η, weights without.
        eta = positive(self.duals["eta"])
        q_real = states(q_sampled)
        lse = torch.logsumexp(q_real / eta, 1).mean()
        eta_loss = (eta * c["epsilon"] + eta * (lse - math.log(n))).sum()
        weights = torch.softmax(q_real / eta.detach(), -1)  # [m, n], no gradient
        kl_q_rel = (weights * (weights * n).clamp(min=1e-30).log()).sum(-1).mean() / c["epsilon"]

        # M-step: decoupled mean (target std) and covariance (target mean), all real states.
        all_mean, all_std = self.gaussian("policy", obs)
        mean, std, s_mean, s_std = (states(x) for x in (all_mean, all_std, t_mean, t_std))
        sampled_real = states(sampled, 1)
        lp_mean = log_prob(sampled_real, mean.unsqueeze(0), s_std.unsqueeze(0))
        lp_cov = log_prob(sampled_real, s_mean.unsqueeze(0), std.unsqueeze(0))
        weighted_ll = (weights.t() * (lp_mean + lp_cov)).sum(0).mean()
        kl_mean = ((mean - s_mean).square() / (s_std.square() * 2.0)).sum(-1).mean()
        ratio = s_std.square() / std.square()
        kl_cov = (((ratio - 1.0) - ratio.log()) * 0.5).sum(-1).mean()
        alpha_mean, alpha_cov = positive(self.duals["alpha_mean"]), positive(self.duals["alpha_cov"])
        policy_loss = (-weighted_ll + (alpha_mean.detach() * kl_mean).sum()) + (alpha_cov.detach() * kl_cov).sum()
        alpha_loss = (alpha_mean * (c["epsilon_mean"] - kl_mean.detach())
                      + alpha_cov * (c["epsilon_cov"] - kl_cov.detach())).sum()

        # BC on the logged actions (first T states): the policy and the proposal.
        bc_loss = -steps(log_prob(actions, first_t(all_mean), first_t(all_std))).mean()
        p_mean, p_std = self.gaussian("proposal", obs_t)
        proposal_bc = -steps(log_prob(actions, p_mean, p_std)).mean()

        total = ((critic_loss + policy_loss * c["mpo_weight"]) + bc_loss * c["bc_weight"]) + ((eta_loss + alpha_loss) + proposal_bc)
        return {"critic": critic_loss, "policy": policy_loss, "bc": bc_loss, "proposal_bc": proposal_bc,
                "eta": eta_loss, "alpha": alpha_loss, "total": total, "kl_mean": kl_mean, "kl_cov": kl_cov,
                "temperature": eta, "alpha_mean": alpha_mean, "alpha_cov": alpha_cov,
                "q_mean": states(values).double().mean(), "kl_q_rel": kl_q_rel}

    def step(self, batch, noise):
        self.losses(batch, noise)["total"].backward()  # the four parts share no parameters
        for opt in self.opts.values():
            opt.step()
        self.steps += 1
        if self.steps % self.cfg["target_period"] == 0:
            with torch.no_grad():
                for src, dst in (("policy", "target_policy"), ("critic", "target_critic")):
                    for name, p in self.p[src].items():
                        self.p[dst][name].copy_(p)
