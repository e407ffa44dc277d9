"""The cross-simulator suite as tests: every check of `pmtg_reference.suite`
asserted at issue 10's tolerance.

The checks that this project's model does not meet yet are marked
`xfail(strict=True)` with the measured cause (docs/fidelity.md has the
evidence): the suite runs them, prints both figures, and fails the moment
one of them starts passing, so the mark cannot go stale silently.
"""

from __future__ import annotations

import numpy as np
import pytest

from pmtg_reference import mirror, suite

# (group, case prefix, metric) -> why it is known to fail; see docs/fidelity.md.
KNOWN_GAPS = {
    ("TG replay", "walk-s2", "forward distance (m)"): "the reference's rail rub is intermittent and violent (mean 131 N, p95 535 N), ours steady (45 N): "
    "it brakes the reference's walk more (8.3 m here, 6.0 there; a stiffer link contact here gives 4.5-6.8 m, chaotically)",
    ("TG replay", "fast-s2", "forward distance (m)"): "the reference's 2 ms step: its rail rub brakes this gait to 11.3 m at 2 ms; "
    "refined to 0.5 / 0.25 ms the rub nearly vanishes and it goes 18.6 / 18.7 m, where ours (converged at 2 ms) goes 16.8-17.1 m",
    ("TG replay", "fast-s2", "roll std (rad)"): "the reference's 2 ms step: 0.093 at 2 ms, 0.043 / 0.042 at 0.5 / 0.25 ms; ours 0.045-0.048",
    ("TG replay", "fast-s2", "pitch std (rad)"): "the reference's 2 ms step: 0.034 at 2 ms, 0.017 at 0.5 / 0.25 ms; ours 0.017-0.018",
    ("TG replay", "bound-s2", "forward distance (m)"): "the reference's front motors stall in the fast forward swing at t = 0.65 s and it hops backwards; ours sweep through",
    ("TG replay", "bound-s2", "roll std (rad)"): "follows from the diverging bound",
    ("TG replay", "bound-s2", "pitch std (rad)"): "follows from the diverging bound",
    # Session 5's walk TG (searched over 25 s episodes) and session 3's fast and
    # bound TGs, optimised on the matched model (docs/results/tg-*/tg.toml).
    ("TG replay", "walk", "pitch std (rad)"): "the reference pitches twice as much while walking (0.042 against 0.022; its "
    "excess is at 6.4 Hz, twice the gait frequency, and a 0.28 Hz drift; mean pitch +0.010 there, -0.035 here); the static "
    "pose of the same TG matches within 0.0015 rad, the rail contact is not it (0.039 without it there), and no model key "
    "moves ours above 0.029",
    ("TG replay", "bound", "forward distance (m)"): "as the walk: less braking from the rail rub here (9.2 m against 6.3 m)",
    ("TG replay", "bound", "roll std (rad)"): "the reference rolls 2.8x more (rail contact) and turns (-2 rad)",
}


def _params(checks_of):
    out = []
    for args, checks in checks_of:
        for c in checks:
            key = (c.group, c.case.split(" ")[0], c.metric)
            marks = [pytest.mark.xfail(strict=True, reason=KNOWN_GAPS[key])] if key in KNOWN_GAPS else []
            out.append(pytest.param(c, id=f"{c.group}: {c.case}: {c.metric}", marks=marks))
    return out


def _assert(c: suite.Check) -> None:
    print(c.row())
    assert c.passed, f"{c.case}, {c.metric}: here {c.ours}, reference {c.reference}, tolerance {c.tolerance}"


@pytest.mark.parametrize("check", _params([((n, m, h), suite.motor_step_checks(n, m, h)) for n, m, h in suite.STEPS]))
def test_motor_step(check):
    _assert(check)


@pytest.mark.parametrize("check", _params([((n, e), suite.stand_checks(n, e)) for n, e in suite.STANDS]))
def test_standing_height(check):
    _assert(check)


@pytest.mark.parametrize("check", _params([((n,), suite.replay_checks(n)) for n in suite.TG_FILES]))
def test_tg_replay(check):
    _assert(check)


@pytest.mark.parametrize("check", _params([((), suite.mirror_checks())]))
def test_mirror_matches_this_projects_env(check):
    _assert(check)


def test_a_policy_file_runs_in_the_mirror():
    """The committed slow-walk policy runs closed loop in the reference for a
    short pushed episode, and the mirror reports the success bar's metric (and
    calls an `on_step` hook after the reset and each step)."""
    import json
    import tempfile

    with open(suite.REPO / "docs/results/minitaur-walk-pmtg.policy.json") as f:
        policy = json.load(f)
    policy["config"]["episode_seconds"] = 3.0
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
        json.dump(policy, f)
    seen = []
    r = mirror.run_policy(f.name, seed=1000003, on_step=lambda env, info: seen.append(info))
    assert r["steps"] == 300 and not r["fell"]
    assert 0.0 <= r["speed_error"] < 0.4
    # The hook sees the reset (no info) and then every step's info.
    assert len(seen) == 301 and seen[0] is None and seen[-1]["yaw"] == r["yaw"]


def test_the_mirror_runs_mlp_policy_files_as_pmtg_ars_does():
    """The hand-computed MLP example of core/src/policy.rs's unit test, as a
    format-2 policy file: the mirror's forward pass gives the same actions."""
    policy = {
        "format": 2, "architecture": "mlp:2:relu", "output": "clip",
        "obs_mean": [0.0, 0.0], "obs_std": [1.0, 2.0],
        "layers": [{"weights": [[1.0, -1.0], [0.5, 0.5]], "bias": [0.0, -10.0]},
                   {"weights": [[1.0, 0.0], [0.0, 1.0]], "bias": [0.25, 1.0]}],
    }
    act = mirror.make_policy(policy)
    low, high = np.array([-1.0, 0.0]), np.array([1.0, 4.0])
    for obs, want in [([0.5, 2.0], [0.25, 1.0]), ([-0.5, 0.0], [0.25, 1.0]), ([2.0, -2.0], [1.0, 1.0])]:
        assert act(np.array(obs), low, high).tolist() == want
    linear = {"weights": [[1.0, 0.0], [0.0, 10.0]], "obs_mean": [1.0, 0.0], "obs_std": [2.0, 1.0], "output": "clip"}
    assert mirror.make_policy(linear)(np.array([3.0, 0.2]), low, high).tolist() == [1.0, 2.0]


def test_the_mirror_refuses_the_chassis_shake_and_surge_and_transfer_drops_them(tmp_path):
    """The shake, the surge, the yaw torque and the stride asymmetry are
    training disturbances the mirror does not apply: asked for, each is
    refused by name; a policy trained with them randomised runs on the
    nominal config (all 0) in both simulators."""
    import json

    from pmtg_reference import transfer

    disturbances = {"shake_pitch_torque": 2.5, "surge_force": 6.0, "yaw_torque": -0.5, "stride_asymmetry": 0.05}
    for key, value in disturbances.items():
        with pytest.raises(ValueError, match=key):
            mirror.MirrorEnv({key: value})
    mirror.MirrorEnv(dict.fromkeys(disturbances, 0.0))
    src = suite.REPO / "docs/fidelity/session12/walk-shake-seed1.best-policy.json"
    p = json.loads(src.read_text())
    assert p["config"]["randomize_shake_pitch_torque"] > 0
    out = json.loads(transfer.nominal(src, tmp_path).read_text())["config"]
    assert not any(k.startswith(("shake_", "randomize_shake_")) for k in out)
    # Each further disturbance randomised on top: all of them dropped.
    dropped = ["shake_", "randomize_shake_"]
    for name, key, (value, width) in [("surged", "surge_force", (5.0, 5.0)), ("turned", "yaw_torque", (0.0, 1.0)),
                                      ("skewed", "stride_asymmetry", (0.0, 0.05))]:
        p["config"].update({key: value, f"randomize_{key}": width})
        (tmp_path / name).mkdir()
        randomised = tmp_path / name / src.name
        randomised.write_text(json.dumps(p))
        out = json.loads(transfer.nominal(randomised, tmp_path).read_text())["config"]
        dropped += [key, f"randomize_{key}"]
        assert not any(k.startswith(tuple(dropped)) for k in out), (name, sorted(out))


def test_the_bar_is_no_fall_and_a_speed_error_at_most_its_bound():
    """`transfer.meets` is the one rule the transfer tables and the session
    scripts count with: the bound itself meets it, a fall never does, the fast
    walk's bound is passed in; `all_meet` is every episode (3 of 3 there)."""
    from pmtg_reference import transfer

    assert transfer.meets({"fell": False, "speed_error": 0.08})
    assert not transfer.meets({"fell": False, "speed_error": 0.0801})
    assert not transfer.meets({"fell": True, "speed_error": 0.01})
    assert transfer.meets({"fell": False, "speed_error": 0.15}, bar=0.16)
    eps = [{"fell": False, "speed_error": e} for e in (0.05, 0.07, 0.081)]
    assert not transfer.all_meet(eps) and transfer.all_meet(eps[:2])
    assert transfer.cell(eps, 0.08) == "0.050-0.081 m/s, 0 falls, 2/3 meet the bar"


def test_policies_are_named_paths_or_bare_paths_and_an_empty_entry_is_refused():
    """`transfer --policies`: `name=path` or a bare path (its own name); the
    fast walk's bar where the entry says fast; an entry without a path is
    refused by name, not an IndexError."""
    from pmtg_reference import transfer

    got = transfer.parse_policies("a=docs/x.json,docs/walk-fast-seed2.best-policy.json")
    assert got == [("a", "docs/x.json", transfer.SLOW_BAR),
                   ("docs/walk-fast-seed2.best-policy.json", "docs/walk-fast-seed2.best-policy.json", transfer.FAST_BAR)]
    with pytest.raises(SystemExit, match="entry 'b=' has no path"):
        transfer.parse_policies("a=docs/x.json,b=")


def test_the_suites_set_changes_this_projects_side_only(monkeypatch):
    """`suite --set KEY=VALUE` runs this project's side with a model key
    changed (here the pre-suite capsule feet, which stand 4.5 mm higher) and
    leaves an experiment's own keys and the reference alone."""
    from pmtg_reference import ours

    default = suite.stand_checks("all motors pi/2", 0.0)[0]
    monkeypatch.setitem(ours.MODEL_OVERRIDES, "foot_shape", "capsule")
    capsule = suite.stand_checks("all motors pi/2", 0.0)[0]
    assert capsule.reference == default.reference
    assert capsule.ours > default.ours + 0.002, (capsule.ours, default.ours)
    # The experiment's own keys win over --set (a trace without pushes stays so).
    monkeypatch.setitem(ours.MODEL_OVERRIDES, "pushes", "true")
    t = ours.trace(config={"pushes": False, "episode_seconds": 1.0})
    assert max(abs(r["push_force"]) for r in t["rows"]) == 0.0


def test_the_mirror_observes_the_low_passed_speed_as_the_env_does():
    """`speed_observation_tau` > 0 appends measured_speed (env.rs): the
    step's forward speed through the same first-order low-pass, 0 at reset;
    off, the observation is the paper's seven elements."""
    tau, dt = 0.3, 0.01
    plain = mirror.MirrorEnv({"pushes": False, "episode_seconds": 1.0})
    assert len(plain.reset(0)) == 7
    plain.close()
    env = mirror.MirrorEnv({"pushes": False, "episode_seconds": 1.0, "speed_observation_tau": tau})
    obs = env.reset(0)
    assert len(obs) == 8 and obs[7] == 0.0
    s, top = 0.0, 0.0
    for _ in range(100):
        obs, _, term, trunc, info = env.step(np.zeros(11, dtype=np.float32))
        s += dt / (tau + dt) * (info["forward_speed"] - s)
        assert abs(float(obs[7]) - s) < 1e-6
        top = max(top, abs(s))
        if term or trunc:
            break
    env.close()
    assert top > 0.01, "the open-loop walk's estimate never moved"


def test_the_mirror_observes_the_clamped_speed_error_integral_as_the_env_does():
    """`speed_integral_limit` > 0 appends speed_error_integral after
    measured_speed (env.rs): the sum of (target - forward speed) x dt,
    clamped to the limit, 0 at reset."""
    limit, dt = 0.05, 0.01
    env = mirror.MirrorEnv({"pushes": False, "episode_seconds": 4.0, "v_max": 0.8,
                            "speed_observation_tau": 0.3, "speed_integral_limit": limit})
    obs = env.reset(0)
    assert len(obs) == 9 and obs[8] == 0.0
    i, clamped, behind = 0.0, 0, 0
    for _ in range(400):
        obs, _, term, trunc, info = env.step(np.zeros(11, dtype=np.float32))
        i = min(max(i + (info["target_speed"] - info["forward_speed"]) * dt, -limit), limit)
        assert abs(float(obs[8]) - i) < 1e-6
        clamped += abs(i) == limit
        behind += i > 0
        if term or trunc:
            break
    env.close()
    assert clamped > 10 and behind > 10, (clamped, behind)


def test_the_mirror_observes_the_heading_last_as_the_env_does():
    """`yaw_observation` appends yaw, the chassis' heading about world z
    (robot.rs' Robot::yaw: the body x axis' angle), after every other element."""
    env = mirror.MirrorEnv({"pushes": False, "episode_seconds": 3.0, "speed_integral_limit": 0.3,
                            "yaw_observation": True})
    obs = env.reset(0)
    assert len(obs) == 9 and abs(float(obs[8])) < 0.01
    turned = 0.0
    for _ in range(250):
        a = np.zeros(11, dtype=np.float32)
        a[0] = a[2] = 0.1
        obs, _, term, trunc, info = env.step(a)
        assert abs(float(obs[8]) - env.heading()) < 1e-6
        # the heading and pybullet's Euler yaw agree while the chassis is nearly level
        assert abs(float(obs[8]) - info["yaw"]) < 0.05
        turned = max(turned, abs(float(obs[8])))
        if term or trunc:
            break
    env.close()
    assert turned > 0.01, turned


def _reward_term_on_the_walk(key, cost, term):
    """A 2 s open-loop walk in the mirror with the training term `key` =
    `cost`: each step's reward is the paper's minus `cost * term(env)`.
    Returns each step's `term(env)`."""
    env = mirror.MirrorEnv({"pushes": False, "episode_seconds": 2.0, key: cost})
    env.reset(0)
    seen = []
    while True:
        _, r, done, trunc, info = env.step(np.zeros(11, dtype=np.float32))
        x = term(env)
        assert abs(r - (env.reward(info["forward_speed"], info["target_speed"]) - cost * x)) < 1e-12
        seen.append(x)
        if done or trunc:
            break
    env.close()
    return seen


def test_the_mirror_takes_the_heading_cost_off_the_reward_as_the_env_does():
    """`heading_cost` > 0 (a training term, env.rs): each step's reward loses
    that much per radian of the chassis' |heading| after the step."""
    turned = max(_reward_term_on_the_walk("heading_cost", 0.05, lambda env: abs(env.heading())))
    assert turned > 0.001, "the open-loop walk never turned: the test checks nothing"


def test_the_mirror_takes_the_self_contact_cost_off_the_reward_as_the_env_does():
    """`self_contact_cost` > 0 (a training term, env.rs): each step's reward
    loses that much per newton of the robot's contacts with itself after the
    step's last physics step; 0 leaves the paper's reward."""
    forces = _reward_term_on_the_walk("self_contact_cost", 0.002, lambda env: env.self_contact_force())
    touched = sum(f > 0 for f in forces)
    assert touched > 0, "the open-loop walk never touched a side rail: the test checks nothing"


def test_the_mirror_clamps_the_height_to_its_band_as_the_env_does():
    """`tg_height_band` keeps the applied TG height within the band around
    tg_nominal_height (core/src/tg.rs `h_band`); the mirror's TG outputs equal
    this project's for the same random actions, and the band bites."""
    from pmtg_reference import ours

    band = 0.05
    t = ours.trace(config={"episode_seconds": 3.0, "tg_height_band": band}, random_actions=11)
    assert mirror.check_tg(t) <= 1e-6
    h0 = float(t["config"]["tg_nominal_height"])
    heights = np.array([r["tg_height"] for r in t["rows"]])
    assert np.all(np.abs(heights - h0) <= band + 1e-6), (heights.min(), heights.max())
    assert np.mean(np.abs(np.abs(heights - h0) - band) < 1e-6) > 0.5, "random deltas of +-0.5 rad should mostly sit on the band's edges"
    free = ours.trace(config={"episode_seconds": 3.0}, random_actions=11)
    assert np.max(np.abs(np.array([r["tg_height"] for r in free["rows"]]) - h0)) > 0.2, "without a band the height moves freely"
