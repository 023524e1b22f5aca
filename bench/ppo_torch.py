"""The PPO update of `tacl bench ppo`, in PyTorch from Python, for comparison.

Same networks as tacl-learn (Extreme Parkour teacher sizes), same update:
5 epochs x 4 minibatches over one permutation, clipped surrogate and value
loss, entropy 0.01, KL-adaptive learning rate, gradient-norm clip 1.0, Adam.
One untimed warm-up update, then the median of --repeats timed ones. Prints JSON on stdout.

    python bench/ppo_torch.py --envs 4096 --steps 24 --threads 2
"""

import argparse
import json
import math
import time

import torch
import torch.nn as nn

N_PROPRIO, N_SCAN, N_PE, N_PL, HIST = 53, 132, 9, 29, 10
N_OBS = N_PROPRIO * (1 + HIST) + N_SCAN + N_PE + N_PL
N_ACT = 12


def mlp(sizes, last_act=None):
    layers = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers.append(nn.ELU())
    if last_act is not None:
        layers.append(last_act)
    return nn.Sequential(*layers)


class ActorCritic(nn.Module):
    def __init__(self):
        super().__init__()
        self.scan = mlp([N_SCAN, 128, 64, 32], nn.Tanh())
        self.priv = mlp([N_PL, 64, 20], nn.ELU())
        self.backbone = mlp([N_PROPRIO + 32 + N_PE + 20, 512, 256, 128, N_ACT])
        self.critic = mlp([N_OBS, 512, 256, 128, 1])
        self.std = nn.Parameter(torch.ones(N_ACT))

    def mean(self, obs):
        p = obs[:, :N_PROPRIO]
        s = obs[:, N_PROPRIO:N_PROPRIO + N_SCAN]
        pe = obs[:, N_PROPRIO + N_SCAN:N_PROPRIO + N_SCAN + N_PE]
        pl = obs[:, N_PROPRIO + N_SCAN + N_PE:N_PROPRIO + N_SCAN + N_PE + N_PL]
        return self.backbone(torch.cat([p, self.scan(s), pe, self.priv(pl)], dim=1))

    def value(self, obs):
        return self.critic(obs).squeeze(1)

    def log_prob(self, mean, actions):
        var = self.std ** 2
        lp = -((actions - mean) ** 2) / (2 * var) - torch.log(self.std) - 0.5 * math.log(2 * math.pi)
        return lp.sum(-1)

    def entropy(self):
        return (0.5 + 0.5 * math.log(2 * math.pi) + torch.log(self.std)).sum()


def update(ac, opt, lr, batch, epochs=5, minibatches=4, clip=0.2, desired_kl=0.01):
    obs, actions, old_lp, old_v, returns, adv, old_mu, old_sigma = batch
    adv = (adv - adv.mean()) / (adv.std() + 1e-8)
    n = obs.shape[0]
    perm = torch.randperm(n, device=batch[0].device)
    mb = n // minibatches
    for _ in range(epochs):
        for m in range(minibatches):
            idx = perm[m * mb:(m + 1) * mb]
            o = obs[idx]
            mean = ac.mean(o)
            lp = ac.log_prob(mean, actions[idx])
            v = ac.value(o)
            ent = ac.entropy()
            with torch.no_grad():
                sigma = ac.std.expand_as(mean)
                mu0, s0 = old_mu[idx], old_sigma[idx]
                kl = (torch.log(sigma / s0 + 1e-5) + (s0 ** 2 + (mu0 - mean) ** 2) / (2 * sigma ** 2) - 0.5).sum(-1).mean().item()
            if kl > 2 * desired_kl:
                lr = max(1e-5, lr / 1.5)
            elif 0 < kl < desired_kl / 2:
                lr = min(1e-2, lr * 1.5)
            for g in opt.param_groups:
                g["lr"] = lr
            ratio = torch.exp(lp - old_lp[idx])
            a = adv[idx]
            surrogate = torch.max(-a * ratio, -a * torch.clamp(ratio, 1 - clip, 1 + clip)).mean()
            vc = old_v[idx] + (v - old_v[idx]).clamp(-clip, clip)
            r = returns[idx]
            value_loss = torch.max((v - r) ** 2, (vc - r) ** 2).mean()
            loss = surrogate + value_loss - 0.01 * ent
            opt.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(ac.parameters(), 1.0)
            opt.step()
    return lr


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--envs", type=int, default=4096)
    ap.add_argument("--steps", type=int, default=24)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--device", default="cpu", help="cpu or cuda[:N] (the full torch wheel)")
    a = ap.parse_args()
    dev = torch.device(a.device)
    torch.set_num_threads(a.threads)
    torch.manual_seed(a.seed)
    ac = ActorCritic().to(dev)
    opt = torch.optim.Adam(ac.parameters(), lr=2e-4)
    n = a.envs * a.steps
    obs = torch.rand(n, N_OBS, device=dev) * 2 - 1
    with torch.no_grad():
        mean = ac.mean(obs)
        sigma = ac.std.expand_as(mean).clone()
        actions = mean + sigma * torch.randn_like(mean)
        lp = ac.log_prob(mean, actions)
        v = ac.value(obs)
    returns = v + torch.rand(n, device=dev) * 0.1
    adv = returns - v
    batch = (obs, actions, lp, v, returns, adv, mean, sigma)
    lr = update(ac, opt, 2e-4, batch)
    times = []
    for _ in range(max(1, a.repeats)):
        t = time.perf_counter()
        lr = update(ac, opt, lr, batch)
        if dev.type == "cuda":
            torch.cuda.synchronize(dev)
        times.append(time.perf_counter() - t)
    s = sorted(times)[len(times) // 2]
    print(json.dumps({"batch": n, "seconds": s, "samples_per_s": n * 5 / s, "threads": a.threads, "device": a.device, "torch": torch.__version__}))


if __name__ == "__main__":
    main()
