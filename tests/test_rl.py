"""Logic-CRL (ilcl_lite.rl): Eqs. 10-11 costs and d, trajectory replay, multipliers, a tiny train.

Fast tests only (the navigation training test is tests/test_crl_navigation.py).
"""

import math

import numpy as np
import pytest
import torch

from ilcl_lite.logic import parse, robustness, to_dfa
from ilcl_lite.rl import (CRLConfig, Critics, GradientLagrange, PIDLagrange, Policy,
                          TrajectoryBuffer, cost_threshold, dense_cost, step_costs, train)
from ilcl_lite.task_specs import get_task

GT1 = get_task("navigation-gt1")


# -- Eqs. (10)-(11), d ------------------------------------------------------------------------
def test_dense_cost_eq8():
    rho = np.array([0.5, 1e-9, 0.0, -0.3, -5.0, -np.inf, np.inf])
    c = dense_cost(rho, alpha=0.5, upsilon=1.0)
    np.testing.assert_allclose(c, [0.0, 0.0, 0.5, 0.5 + 0.5 * 0.3, 1.0, 1.0, 0.0])
    c2 = dense_cost(np.array([-0.3]), alpha=0.2, upsilon=0.5)
    np.testing.assert_allclose(c2, [0.2 + 0.8 / 0.5 * 0.3])
    with pytest.raises(ValueError):
        dense_cost(rho, alpha=1.5)
    with pytest.raises(ValueError):
        dense_cost(rho, upsilon=0.0)
    with pytest.raises(ValueError):
        dense_cost(np.array([np.nan]))


def test_step_costs_uniform_and_delay():
    c = np.array([0.0, 0.7, 1.0])
    u = step_costs(c, 5)
    assert u.shape == (3, 5) and (u == c[:, None]).all()
    d = step_costs(c, 5, delay=True)
    assert (d[:, :-1] == 0).all() and (d[:, -1] == c).all()
    assert cost_threshold(0.5, 0.5, 10) == pytest.approx(0.025)
    with pytest.raises(ValueError):
        cost_threshold(0.5, 0.5, 0)


# -- replay buffer -----------------------------------------------------------------------
def _random_trajs(rng, n, T=6, k=3, m=2):
    states = rng.normal(size=(n, T + 1, k))
    return states, rng.uniform(-1, 1, (n, T, m)), rng.normal(size=(n, T))


@pytest.mark.parametrize("delay", [False, True])
def test_buffer_redistribution(delay):
    rng = np.random.default_rng(0)
    phi = parse("G s0 < 0.8 & F s1 > 0.5")
    buf = TrajectoryBuffer(50, 6, 3, 2, phi, alpha=0.5, upsilon=1.0, delay=delay, batch_size=64)
    s, a, r = _random_trajs(rng, 20)
    traj_cost = buf.add(s, a, r)
    rho = robustness(phi, s)
    np.testing.assert_allclose(traj_cost, dense_cost(rho, 0.5, 1.0))
    assert ((rho <= 0) == (traj_cost >= 0.5)).all() and (traj_cost[rho > 0] == 0).all()
    costs = buf.step_costs_of(np.arange(20))
    traj_cost = traj_cost.astype(np.float32)     # the replay stores float32
    if delay:        # ILCL-Delay: only the last step carries C'(xi)
        np.testing.assert_array_equal(costs[:, -1], traj_cost)
        assert (costs[:, :-1] == 0).all()
    else:            # Eq. (11): every step carries exactly its trajectory's C'(xi)
        np.testing.assert_array_equal(costs, np.repeat(traj_cost[:, None], 6, 1))
    # the sampled costs are those of the sampled trajectory
    obs, act, rew, cost, nobs, done = buf.sample()
    assert obs.dtype == torch.float32 and obs.shape == (64, 3 + buf.n_q + 1)
    i, t = buf._i.numpy(), buf._t.numpy()
    np.testing.assert_allclose(cost.numpy(), costs[i, t], rtol=1e-6)
    np.testing.assert_allclose(rew.numpy(), r[i, t], rtol=1e-6)
    np.testing.assert_allclose(obs[:, :3].numpy(), s[i, t], rtol=1e-6)
    np.testing.assert_allclose(nobs[:, :3].numpy(), s[i, t + 1], rtol=1e-6)
    np.testing.assert_allclose(obs[:, -1].numpy(), t / 6, rtol=1e-6)
    np.testing.assert_array_equal(done.numpy(), (t == 5).astype(np.float32))
    # DFA states: the state after s_0..s_t, one-hot in the input
    q = to_dfa(phi).run(s)[:, 1:]
    np.testing.assert_array_equal(buf.q[:20], q)
    np.testing.assert_array_equal(obs[:, 3:3 + buf.n_q].argmax(1).numpy(), q[i, t])
    assert (obs[:, 3:3 + buf.n_q].sum(1) == 1).all()


def test_buffer_relabel_and_persistent_slots():
    rng = np.random.default_rng(1)
    phi1, phi2 = parse("G s0 < 0.8"), parse("s1 > 0 U s2 > 1")
    buf = TrajectoryBuffer(10, 6, 3, 2, phi1, batch_size=8)
    expert = _random_trajs(rng, 3)
    buf.add(*expert, persistent=True)
    for _ in range(5):
        buf.add(*_random_trajs(rng, 4))
    np.testing.assert_array_equal(buf.states[:3], expert[0])     # never overwritten
    assert buf.size == 10
    with pytest.raises(ValueError):
        buf.add(*expert, persistent=True)
    buf.relabel(phi2)
    rho = robustness(phi2, buf.states)
    np.testing.assert_allclose(buf.traj_cost, dense_cost(rho))
    np.testing.assert_array_equal(buf.q, to_dfa(phi2).run(buf.states)[:, 1:])
    assert buf.sample()[0].shape == (8, 3 + to_dfa(phi2).n_states + 1)
    with pytest.raises(ValueError, match="states"):
        buf.add(expert[0][:, :-1], expert[1], expert[2])


def test_buffer_reward_cap_outside_accepting_states():
    """IV-C: steps into non-accepting DFA states earn at most the cap; relabel re-caps."""
    T = 4
    s = np.zeros((2, T + 1, 3))
    s[0, 3:, 0] = 1.0                       # trace 0 reaches s0 > 0.5 at t = 3; trace 1 never
    r = np.array([[2.0, -1.0, 2.0, 2.0], [2.0, 2.0, -3.0, 2.0]])
    buf = TrajectoryBuffer(4, T, 3, 1, parse("F s0 > 0.5"), batch_size=4, reward_cap=0.0)
    buf.add(s, np.zeros((2, T, 1)), r)
    stored = buf.rewards.numpy().reshape(4, T)[:2]
    # step t leads to q_{t+1}: accepting from s_3 on in trace 0, never in trace 1
    np.testing.assert_array_equal(stored, [[0.0, -1.0, 2.0, 2.0], [0.0, 0.0, -3.0, 0.0]])
    buf.relabel(parse("G s0 < 5"))          # always accepting: the env's rewards again
    np.testing.assert_array_equal(buf.rewards.numpy().reshape(4, T)[:2], r)
    with pytest.raises(ValueError, match="reward_cap"):
        TrajectoryBuffer(4, T, 3, 1, parse("F s0 > 0.5"), reward_cap=float("nan"))


def test_buffer_persistent_share_of_batches():
    rng = np.random.default_rng(2)
    buf = TrajectoryBuffer(40, 6, 3, 2, parse("G s0 < 0.8"), batch_size=16, persistent_ratio=0.5)
    buf.add(*_random_trajs(rng, 2), persistent=True)
    buf.add(*_random_trajs(rng, 30))
    for _ in range(20):
        buf.sample()
        assert (buf._i[:8] < 2).all() and (buf._i < 32).all()


# -- multiplier --------------------------------------------------------------------------
@pytest.mark.parametrize("make", [lambda d: GradientLagrange(d, lr=0.5),
                                  lambda d: PIDLagrange(d, kp=1.0, ki=0.5)])
def test_lambda_rises_while_violating_and_falls_otherwise(make):
    d = cost_threshold(0.5, 0.5, 10)
    lag = make(d)
    values = [lag.update(0.6) for _ in range(10)]                 # violations above d
    assert all(b > a for a, b in zip(values, values[1:])) and values[-1] > 0
    falling = [lag.update(0.0) for _ in range(2000)]              # satisfied
    assert all(b <= a for a, b in zip(falling, falling[1:]))
    assert falling[0] < values[-1] and falling[-1] == 0.0          # projected onto lambda >= 0
    assert lag.update(d) == 0.0                                    # at the threshold: stays


def test_lambda_step_proportional_to_violation():
    lag_small, lag_big = GradientLagrange(0.0, lr=1.0), GradientLagrange(0.0, lr=1.0)
    assert lag_big.update(0.8) == pytest.approx(8 * lag_small.update(0.1))


# -- networks ----------------------------------------------------------------------------
def test_batched_critics_match_independent_mlps():
    torch.manual_seed(0)
    c = Critics(5, 8, 3)
    x = torch.randn(4, 5)
    out = c(x)
    for j in range(3):
        h = torch.relu(x @ c.w1[j] + c.b1[j])
        h = torch.relu(h @ c.w2[j] + c.b2[j])
        torch.testing.assert_close(out[j], (h @ c.w3[j] + c.b3[j])[:, 0])


# -- env batch, tiny training, policy I/O ------------------------------------------------
def test_train_tiny_save_load_sample(tmp_path):
    from ilcl_lite.data import load_demos

    phi = GT1.gt_formula()
    cfg = CRLConfig(total_steps=400, num_envs=4, hidden=16, batch_size=32, utd=0.25,
                    learning_starts=100, progress=False)
    pol = train(GT1.env_id, phi, cfg, demos=load_demos("navigation-gt1"), seed=3)
    h = pol.history
    assert len(h["step"]) == 4 and h["updates"][-1] > 0 and (h["lambda"] >= 0).all()
    ro = pol.sample(6, seed=5, num_envs=3)
    assert ro.states.shape == (6, 26, 10) and ro.rho.shape == (6,)
    np.testing.assert_allclose(ro.rho, robustness(phi, ro.states))
    again = pol.sample(6, seed=5, num_envs=3)
    np.testing.assert_array_equal(ro.states, again.states)
    pol.save(tmp_path / "p.pt")
    back = Policy.load(tmp_path / "p.pt")
    assert back.phi == phi and back.env_id == GT1.env_id
    np.testing.assert_array_equal(back.sample(6, seed=5, num_envs=3).actions, ro.actions)
    # determinism of training given the seed
    pol2 = train(GT1.env_id, phi, cfg, demos=load_demos("navigation-gt1"), seed=3)
    np.testing.assert_array_equal(pol2.history["return"], h["return"])


def test_bad_input():
    with pytest.raises(ValueError, match="lagrangian"):
        CRLConfig(lagrangian="adam")
    with pytest.raises(ValueError, match="cost_critics must be 1 or 2"):
        CRLConfig(cost_critics=3)
    with pytest.raises(TypeError, match="Formula"):
        train(GT1.env_id, "G s4 > 0.2", CRLConfig(total_steps=10, progress=False))

    class Bad:
        states = np.zeros((2, 10, 10))
        actions = np.zeros((2, 9, 2))
        rewards = np.zeros((2, 9))

    with pytest.raises(ValueError, match="demos"):
        train(GT1.env_id, GT1.gt_formula(), CRLConfig(total_steps=10, progress=False), demos=Bad())


# -- ensembles ---------------------------------------------------------------------------
TINY = dict(total_steps=400, num_envs=4, hidden=16, batch_size=32, utd=0.25, learning_starts=100,
            progress=False)


def test_ensemble_actor_members_export_exactly():
    from ilcl_lite.rl.sac_lagrangian import EnsembleActor

    ens = EnsembleActor(7, 2, 16, seeds=[0, 1, 2])
    x = torch.randn(3, 5, 7)
    x[:, :, 4:6] = 0.0                                  # padded one-hot columns of member 1
    mean = ens(x)[0]
    for e, rows in enumerate([range(7), [0, 1, 2, 3, 6], range(7)]):
        actor = ens.member(e, rows, [-1.0, -2.0], [1.0, 2.0])
        torch.testing.assert_close(actor(x[e][:, list(rows)])[0], mean[e])
        torch.testing.assert_close(actor.to_env(torch.ones(1, 2)), torch.tensor([[1.0, 2.0]]))
    assert not torch.equal(ens.w1[0], ens.w1[1])          # members start from their own seeds
    torch.testing.assert_close(EnsembleActor(7, 2, 16, seeds=[1]).w1[0], ens.w1[1])


def test_ensemble_update_keeps_members_apart():
    """One batched step: a member's new weights do not depend on another member's batch."""
    from ilcl_lite.rl.sac_lagrangian import SACLag

    def step(perturb):
        agent = SACLag(CRLConfig(**TINY), 9, 2, seeds=[0, 1])
        torch.manual_seed(5)
        batch = [torch.rand_like(x) for x in agent.batch]
        if perturb:                                      # (its own generator: same noise)
            g = torch.Generator().manual_seed(9)
            for x in batch:
                x[1] = torch.rand(x[1].shape, generator=g) * 3
        agent.lam = torch.tensor([[0.5], [2.0]])
        for _ in range(2):                               # (Adam's first step is sign-only)
            stats = agent.update(batch)
        assert set(stats) == {"q_loss", "actor_loss", "ent"}
        return agent

    a, b = step(False), step(True)
    moved = []
    for pa, pb in zip(list(a.actor.parameters()) + a.critic_params,
                      list(b.actor.parameters()) + b.critic_params):
        n = len(pa) // 2                                 # rows of member 0
        torch.testing.assert_close(pa[:n], pb[:n])
        moved.append(not torch.allclose(pa[n:], pb[n:]))
    assert all(moved)                                    # member 1 saw its other batch
    torch.testing.assert_close(a.log_ent[0], b.log_ent[0])


def test_ensemble_train_per_member_formulas_save_load(tmp_path):
    from ilcl_lite.data import load_demos
    from ilcl_lite.rl import PerMember

    demos = load_demos("navigation-gt1")
    gt, small = GT1.gt_formula(), parse("G s4 > 0.2")
    assert to_dfa(small).n_states < to_dfa(gt).n_states
    pols = train(GT1.env_id, [gt, small], CRLConfig(**TINY), demos=PerMember([demos, None]),
                 seed=[3, 4], env_kwargs=[{}, {"split": "train"}])
    assert isinstance(pols, list) and len(pols) == 2
    assert [p.phi for p in pols] == [gt, small] and pols[1].env_kwargs == {"split": "train"}
    assert pols[0].obs_dim == 10 + to_dfa(gt).n_states + 1
    assert pols[1].obs_dim == 10 + to_dfa(small).n_states + 1
    for p in pols:
        h = p.history
        assert len(h["step"]) == 4 and h["updates"][-1] > 0 and h["step"][-1] == 400
    assert not np.array_equal(pols[0].history["return"], pols[1].history["return"])
    for e, p in enumerate(pols):
        ro = p.sample(4, seed=5, num_envs=2)
        p.save(tmp_path / f"p{e}.pt")
        back = Policy.load(tmp_path / f"p{e}.pt")
        assert back.phi == p.phi and back.obs_dim == p.obs_dim
        np.testing.assert_array_equal(back.sample(4, seed=5, num_envs=2).actions, ro.actions)
    again = train(GT1.env_id, [gt, small], CRLConfig(**TINY), demos=PerMember([demos, None]),
                  seed=[3, 4], env_kwargs=[{}, {"split": "train"}])
    for p, q in zip(pols, again):
        np.testing.assert_array_equal(p.history["return"], q.history["return"])


def test_ensemble_callback_and_bad_members():
    seen = []

    def cb(stats):
        seen.append(stats)
        return len(seen) == 2                           # stops every member

    pols = train(GT1.env_id, GT1.gt_formula(), CRLConfig(**TINY), seed=[0, 1], callback=cb)
    assert [len(s) for s in seen] == [2, 2] and all(len(p.history["step"]) == 2 for p in pols)
    assert isinstance(seen[0][1]["policy"], Policy) and seen[0][0]["step"] == 100
    with pytest.raises(ValueError, match="phi: 3 values for 2 seeds"):
        train(GT1.env_id, [GT1.gt_formula()] * 3, CRLConfig(**TINY), seed=[0, 1])
    with pytest.raises(ValueError, match="seed"):
        train(GT1.env_id, GT1.gt_formula(), CRLConfig(**TINY), seed=[])
    with pytest.raises(ValueError, match="env_kwargs"):
        train(GT1.env_id, GT1.gt_formula(), CRLConfig(**TINY), seed=[0, 1], env_kwargs=[{}])


def test_ensemble_member_update_is_the_single_seed_update():
    """SACLag of one member takes exactly the step of the single-seed SAC-Lag update before
    ensembles (written out here: nn.Sequential actor, Critics of 3 heads, three fused Adams)."""
    from ilcl_lite.rl.sac_lagrangian import Actor, SACLag

    cfg = CRLConfig(**TINY)
    D, m, B = 9, 2, cfg.batch_size
    agent = SACLag(cfg, D, m, seeds=[0])
    actor = agent.actor.member(0, range(D), [-1.0, -1.0], [1.0, 1.0])
    critics, target = Critics(D + m, cfg.hidden, 3), Critics(D + m, cfg.hidden, 3)
    critics.load_state_dict(agent.critics.state_dict())
    target.load_state_dict(agent.target.state_dict())
    cp, tp = list(critics.parameters()), list(target.parameters())
    c_opt = torch.optim.Adam(cp, lr=cfg.critic_lr, fused=True)
    a_opt = torch.optim.Adam(actor.parameters(), lr=cfg.actor_lr, fused=True)
    log_ent = torch.tensor([math.log(cfg.ent_init)], requires_grad=True)
    e_opt = torch.optim.Adam([log_ent], lr=cfg.ent_lr, fused=True)
    lam = 0.7
    agent.lam = torch.tensor([[lam]])

    def old_update(obs, act, rew, cost, nobs, done):
        ent = float(log_ent.detach().exp())
        with torch.no_grad():
            na, nlogp = actor.sample(nobs)
            qt = target(torch.cat([nobs, na], 1))
            y = rew + cfg.gamma * (1 - done) * (torch.minimum(qt[0], qt[1]) - ent * nlogp)
            yc = cost + cfg.cost_gamma * (1 - done) * qt[2]
            targets = torch.stack([y, y, yc])
        q_loss = (critics(torch.cat([obs, act], 1)) - targets).square().mean(1).sum()
        c_opt.zero_grad()
        q_loss.backward()
        c_opt.step()
        a, logp = actor.sample(obs)
        qa = critics(torch.cat([obs, a], 1), [p.detach() for p in cp])
        actor_loss = (ent * logp - torch.minimum(qa[0], qa[1]) + lam * qa[2]).mean()
        ent_loss = -(log_ent * (logp.detach().mean() - m)).sum()
        a_opt.zero_grad()
        e_opt.zero_grad()
        (actor_loss + ent_loss).backward()
        a_opt.step()
        e_opt.step()
        with torch.no_grad():
            torch._foreach_lerp_(tp, cp, cfg.tau)

    g = torch.Generator().manual_seed(1)
    for i in range(3):
        batch = [torch.rand((1, B, D), generator=g), torch.rand((1, B, m), generator=g) * 2 - 1,
                 torch.randn((1, B), generator=g), torch.rand((1, B), generator=g),
                 torch.rand((1, B, D), generator=g), (torch.rand((1, B), generator=g) < 0.1)
                 .float()]
        torch.manual_seed(100 + i)                         # the same sampling noise for both
        agent.update(batch)
        torch.manual_seed(100 + i)
        old_update(*(x[0] for x in batch))
    new = agent.actor.member(0, range(D), [-1.0, -1.0], [1.0, 1.0])
    for p, q in zip(new.parameters(), actor.parameters()):
        torch.testing.assert_close(p, q, rtol=1e-4, atol=1e-5)
    for p, q in zip(agent.critic_params + agent.target_params, cp + tp):
        torch.testing.assert_close(p, q, rtol=1e-4, atol=1e-5)
    torch.testing.assert_close(agent.log_ent, log_ent.detach(), rtol=1e-5, atol=1e-6)
    assert isinstance(new, Actor)
